"""The ceiling search, successive halving over layouts and ``mkalpha design`` (docs/ceiling-and-design.md)."""
