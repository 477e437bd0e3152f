"""``python -m mkalpha_mj.cli``: the ``mkalpha`` command."""

from mkalpha_mj.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
