"""Fuzzing the command line in-process with bad input (docs/decisions.md D17).

The contract every test here checks, for every generated case: ``cli.main``
exits with status 2, writes exactly one non-empty line to stderr, never a
traceback, and creates, changes or removes no file in the working directory.
The bad input is always refused before any simulation starts, so one case
costs milliseconds: the default run makes well over 10,000 cases in about a
minute on an idle machine, and the ``fuzz_extra`` variants (`make test-fuzz`) about 18,000 more.

Cases: out-of-range and non-integer numbers for every numeric option; bad GP
expressions; bad controller files (bytes, JSON of the wrong shape, mutations
of a valid file, deep nesting, huge numbers); tampered checkpoints, configs
and fitness-cache journals of a real run, with and without a recomputed digest;
options that conflict with a resumed run; and output paths that cannot be
written.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import shutil
import stat
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from mkalpha_mj import cli
from mkalpha_mj.controllers import gp
from mkalpha_mj.controllers.files import controller_from_json
from mkalpha_mj.evolve.controllers.run import load_config
from mkalpha_mj.evolve.loop.files import content_digest

PAPER = "101000010000010"
TABLE_CONTROLLER = {"kind": "table", "layout": PAPER, "table": [0, 1, 2, 3] * 4, "provenance": {}}
FUZZ = {
    "deadline": None,
    "database": None,
    "phases": [Phase.explicit, Phase.generate],  # no shrinking: a missed check runs real work
    "suppress_health_check": [HealthCheck.too_slow, HealthCheck.filter_too_much, HealthCheck.data_too_large],
}


# --------------------------------------------------------------------- harness
def _snapshot(root: Path) -> dict[str, tuple[int, ...]]:
    """Every entry under ``root`` with its type, inode, size and modification time: a file
    created, removed, changed or even rewritten with the same bytes shows."""
    out: dict[str, tuple[int, ...]] = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for name in dirnames + filenames:
            st_ = os.lstat(os.path.join(dirpath, name))
            if stat.S_ISDIR(st_.st_mode):  # a directory's times change when a probe file comes and goes
                out[os.path.join(dirpath, name)] = (st_.st_mode, st_.st_ino)
            else:
                out[os.path.join(dirpath, name)] = (st_.st_mode, st_.st_ino, st_.st_size, st_.st_mtime_ns)
    return out


def run_cli(argv: list[str]) -> tuple[int, str]:
    """``cli.main(argv)`` in-process: its exit status and stderr."""
    err, out = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        try:
            rc = cli.main(argv)
        except SystemExit as exc:
            rc = exc.code if isinstance(exc.code, int) else -1
    return rc, err.getvalue()


def assert_refused(argv: list[str], root: Path) -> None:
    """The contract: exit 2, one non-empty stderr line, no traceback, nothing written under root."""
    before = _snapshot(root)
    rc, err = run_cli(argv)
    after = _snapshot(root)
    assert rc == 2, (argv, rc, err)
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].strip(), (argv, err)
    assert "Traceback" not in err, err
    assert len(lines[0]) <= 600, (argv, len(lines[0]))
    assert before == after, (argv, sorted(set(before.items()) ^ set(after.items())))


@pytest.fixture(scope="module")
def work(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """A working directory with a valid controller, a regular file, and a finished smoke run."""
    root = tmp_path_factory.mktemp("fuzz")
    (root / "ctl.json").write_text(json.dumps(TABLE_CONTROLLER))
    (root / "afile").write_text("not a directory\n")
    (root / "adir").mkdir()
    rc, err = run_cli(
        ["-q", "evolve", "gp", "--budget", "smoke", "--backend", "serial", "-o", str(root / "base")]
    )
    assert rc == 0, err
    yield root


# --------------------------------------------------------------------- numbers
# (command prefix, option, lowest, highest) for every ranged number on the command line
NUMBERS: list[tuple[list[str], str, int, int]] = [
    (["evaluate", "{ctl}"], "--runs", 1, 10_000),
    (["evaluate", "{ctl}"], "--steps", 1, 100_000),
    (["evaluate", "{ctl}"], "--workers", 1, 256),
    (["evaluate", "{ctl}"], "--arena-seed", 0, 2**31 - 1),
    (["evaluate", "{ctl}"], "--seed", 0, 2**32 - 1),
    (["record", "{ctl}", "-o", "{root}/r.rrd"], "--steps", 1, 20_000),
    (["record", "{ctl}", "-o", "{root}/r.rrd"], "--arena-seed", 0, 2**31 - 1),
    (["online", "-o", "{root}/onl"], "--minutes", 1, 10_000),
    (["online", "-o", "{root}/onl"], "--population", 2, 10_000),
    (["online", "-o", "{root}/onl"], "--slice", 1, 10_000),
    (["online", "-o", "{root}/onl"], "--arena-seed", 0, 2**31 - 1),
    (["ga", "--budget", "smoke", "-o", "{root}/ga"], "--population", 2, 100_000),
    (["ga", "--budget", "smoke", "-o", "{root}/ga"], "--evaluations", 1, 10**8),
    (["ga", "--budget", "smoke", "-o", "{root}/ga"], "--max-sensors", 1, 8),
    (["evolve", "gp", "--budget", "smoke", "-o", "{root}/ev"], "--evaluations", 1, 10**8),
    (["evolve", "gp", "--budget", "smoke", "-o", "{root}/ev"], "--checkpoint-every", 1, 10**8),
    (["evolve", "gp", "--budget", "smoke", "-o", "{root}/ev"], "--workers", 1, 256),
    (["evolve", "gp", "--budget", "smoke", "-o", "{root}/ev"], "--seed", 0, 2**32 - 1),
    (["mjcf", "-o", "{root}/m.xml"], "--seed", 0, 2**31 - 1),
    (["bench", "--quick"], "--seed", 0, 2**32 - 1),
]


def _fill(argv: list[str], root: Path) -> list[str]:
    return [a.replace("{root}", str(root)).replace("{ctl}", str(root / "ctl.json")) for a in argv]


@st.composite
def bad_numbers(draw: st.DrawFn) -> tuple[list[str], str, str]:
    prefix, option, lo, hi = draw(st.sampled_from(NUMBERS))
    value = draw(
        st.one_of(
            st.integers(min_value=hi + 1, max_value=hi + 10**40).map(str),
            st.integers(min_value=lo - 10**40, max_value=lo - 1).map(str),
            st.integers(min_value=31, max_value=5000).map(lambda k: "9" * k),
            st.floats(allow_nan=True, allow_infinity=True).map(repr),
            st.text(max_size=30).filter(lambda t: not t.strip().lstrip("+-").isdigit()),
            st.sampled_from(["", " ", "0x10", "1e3", "1_000", "٣", "+", "-", "１２"]),
        )
    )
    return prefix, option, value


def _check_bad_number(case: tuple[list[str], str, str], root: Path) -> None:
    prefix, option, value = case
    if re.fullmatch(r"[+-]?[0-9]{1,30}", value.strip()):
        lo_hi = next((lo, hi) for p, o, lo, hi in NUMBERS if p == prefix and o == option)
        if lo_hi[0] <= int(value) <= lo_hi[1]:
            return  # in range after all (e.g. " 5"): not a bad number
    assert_refused([*_fill(prefix, root), f"{option}={value}"], root)


@settings(max_examples=3000, **FUZZ)
@given(case=bad_numbers())
def test_bad_numbers_are_refused_before_work(work: Path, case: tuple[list[str], str, str]) -> None:
    """Every numeric option outside its stated range, or not a decimal integer, is refused."""
    _check_bad_number(case, work)


@pytest.mark.fuzz_extra
@settings(max_examples=6000, **FUZZ)
@given(case=bad_numbers())
def test_bad_numbers_many(work: Path, case: tuple[list[str], str, str]) -> None:
    """The same, with more cases."""
    _check_bad_number(case, work)


# ------------------------------------------------------------------ expressions
EXPR_ALPHABET = "[]()0123456789+-*&|^<>=!~ x\n"


def _parses(text: str) -> bool:
    try:
        gp.parse(text, 4)
    except ValueError:
        return False
    return True


bad_expressions = st.one_of(
    st.text(alphabet=EXPR_ALPHABET, max_size=40),
    st.text(max_size=20),
    st.integers(min_value=32768, max_value=10**4000).map(str),
    st.integers(min_value=4, max_value=10**50).map(lambda k: f"([{k}] + 1)"),
    st.integers(min_value=1, max_value=3000).map(lambda k: "(" * k + "[0]"),
    st.integers(min_value=1, max_value=3000).map(lambda k: "(" * k + "[0] +" + ")" * k),
    st.tuples(st.sampled_from(["(([0] ^ [1]) + 1)", "[3] << 2", "~[2]"]), st.text(max_size=5)).map("".join),
).filter(lambda t: not _parses(t))


def _check_bad_expression(text: str, command: str, root: Path) -> None:
    if command == "table":
        argv = ["gp", "table", "--", text]
    else:
        argv = ["export-c", f"--expr={text}", "-o", str(root / "c")]
    assert_refused(argv, root)


@settings(max_examples=2000, **FUZZ)
@given(text=bad_expressions, command=st.sampled_from(["table", "export-c"]))
def test_bad_expressions_are_refused(work: Path, text: str, command: str) -> None:
    """Bad GP expressions (syntax, indexes past the sensors, 4,000-digit constants, deep or
    unclosed nesting) are one line for ``gp table`` and ``export-c --expr``, which writes nothing."""
    _check_bad_expression(text, command, work)


@pytest.mark.fuzz_extra
@settings(max_examples=4000, **FUZZ)
@given(text=bad_expressions, command=st.sampled_from(["table", "export-c"]))
def test_bad_expressions_many(work: Path, text: str, command: str) -> None:
    """The same, with more cases."""
    _check_bad_expression(text, command, work)


# ------------------------------------------------------------- controller files
json_values = st.recursive(
    st.one_of(
        st.none(),
        st.booleans(),
        st.integers(min_value=-(10**400), max_value=10**400),
        st.floats(allow_nan=False, allow_infinity=False),
        st.text(max_size=10),
    ),
    lambda inner: st.one_of(
        st.lists(inner, max_size=5), st.dictionaries(st.text(max_size=6), inner, max_size=5)
    ),
    max_leaves=12,
)
FIELDS = ("kind", "layout", "expr", "weights", "hidden", "table", "provenance")


@st.composite
def mutated_controllers(draw: st.DrawFn) -> Any:
    base: dict[str, Any] = draw(
        st.sampled_from(
            [
                dict(TABLE_CONTROLLER),
                {"kind": "gp", "layout": PAPER, "expr": "(([0] ^ [1]) + 1)"},
                {"kind": "nn", "layout": PAPER, "weights": [0.1] * 184, "hidden": 20},
            ]
        )
    )
    for _ in range(draw(st.integers(min_value=1, max_value=3))):
        key = draw(st.sampled_from(FIELDS))
        if draw(st.booleans()):
            base.pop(key, None)
        else:
            base[key] = draw(
                st.one_of(
                    json_values,
                    st.lists(st.integers(min_value=-5, max_value=9), max_size=20),
                    st.lists(st.floats(), min_size=180, max_size=190),
                    st.just([[0.1] * 92, [0.1] * 92]),
                    st.just([10**400] * 184),
                    st.text(alphabet=EXPR_ALPHABET, max_size=20),
                    st.text(alphabet="01", max_size=20),
                )
            )
    return base


def _encode(value: Any) -> bytes:
    return json.dumps(value).encode()


controller_bytes = st.one_of(
    st.binary(max_size=200),
    json_values.map(_encode),
    mutated_controllers().map(_encode),
    st.integers(min_value=1, max_value=200_000).map(lambda k: b"[" * k + b"]" * k),
    st.integers(min_value=1, max_value=200_000).map(lambda k: b'{"a":' * k + b"1" + b"}" * k),
    st.integers(min_value=4400, max_value=6000).map(lambda k: b"1" * k),
    st.just(b"\xff\xfe{}"),
    st.just(b'{"kind": "nn", "layout": "' + PAPER.encode() + b'", "weights": [' + b"9" * 400 + b"]}"),
)


def _is_valid_controller(content: bytes) -> bool:
    try:
        controller_from_json(json.loads(content.decode("utf-8")))
    except Exception:  # the CLI must refuse it, whatever the library raises
        return False
    return True


def _check_bad_controller(content: bytes, command: str, root: Path) -> None:
    if _is_valid_controller(content):
        return
    path = root / "bad.json"
    path.write_bytes(content)
    argv = {
        "evaluate": ["evaluate", str(path), "--backend", "serial"],
        "export-c": ["export-c", str(path), "-o", str(root / "c")],
        "record": ["record", str(path), "-o", str(root / "r.rrd")],
    }[command]
    assert_refused(argv, root)


@settings(max_examples=2000, **FUZZ)
@given(content=controller_bytes, command=st.sampled_from(["evaluate", "export-c", "record"]))
def test_bad_controller_files_are_refused(work: Path, content: bytes, command: str) -> None:
    """Bad controller files (any bytes, JSON of the wrong shape, mutations of valid ones, 200,000
    levels of nesting, 400-digit weights) are one line and write nothing, before any episode."""
    _check_bad_controller(content, command, work)


@pytest.mark.fuzz_extra
@settings(max_examples=4000, **FUZZ)
@given(content=controller_bytes, command=st.sampled_from(["evaluate", "export-c", "record"]))
def test_bad_controller_files_many(work: Path, content: bytes, command: str) -> None:
    """The same, with more cases."""
    _check_bad_controller(content, command, work)


@pytest.mark.parametrize("special", ["/dev/zero", "/dev/urandom", "fifo", "dir"])
def test_non_regular_controller_files_are_refused(work: Path, special: str) -> None:
    """A controller "file" that is a device, a FIFO (which would block forever) or a directory
    is refused without being read."""
    if special == "fifo":
        path = work / "ctl.fifo"
        if not path.exists():
            os.mkfifo(path)
        special = str(path)
    elif special == "dir":
        special = str(work / "adir")
    for command in (["evaluate", special], ["export-c", special, "-o", str(work / "c")]):
        assert_refused(command, work)


# ------------------------------------------------------------------ checkpoints
def _tamper(data: Any, draw: st.DrawFn) -> Any:
    """A random change somewhere in a JSON document (a key set, removed or replaced)."""
    if isinstance(data, dict) and data and draw(st.booleans()):
        key = draw(st.sampled_from(sorted(data)))
        choice = draw(st.integers(min_value=0, max_value=2))
        if choice == 0:
            data.pop(key)
        elif choice == 1:
            data[key] = draw(json_values)
        else:
            data[key] = _tamper(data[key], draw)
        return data
    if isinstance(data, list) and data and draw(st.booleans()):
        i = draw(st.integers(min_value=0, max_value=len(data) - 1))
        data[i] = _tamper(data[i], draw) if draw(st.booleans()) else draw(json_values)
        return data
    return draw(json_values)


# semantic damage that a recomputed digest does not hide
RESIGNED = [
    ("evaluations", -5),
    ("evaluations", 10**9),
    ("evaluations", "150"),
    ("since_improvement", -1),
    ("reseeds", -3),
    ("best_fitness", "nan"),
    ("best_fitness", -(10**6)),
    ("fitness", []),
    ("fitness", ["nan"] * 50),
    ("population", [None] * 50),
    ("select", {"rng": {}, "pos": 10**9, "drawn": True}),
    ("init_rng", {"bit_generator": "MT19937"}),
    ("problem_state", {"cache_lines": 10**6}),
    ("problem_state", {"cache_lines": -1}),
    ("problem_state", {"cache_lines": "12"}),
    ("history", [{}] * 100),
]


def _journal_damage(line: list[Any], draw: st.DrawFn) -> list[Any]:
    kind = draw(st.integers(min_value=0, max_value=5))
    if kind == 0:
        line[2][0] = draw(st.one_of(st.integers(min_value=16), st.integers(max_value=-1)))
    elif kind == 1:
        line[3][0] = draw(st.one_of(st.integers(min_value=4), st.integers(max_value=-1)))
    elif kind == 2:
        line[4][draw(st.sampled_from([1, 3, 4, 5, 6]))] = draw(st.integers(max_value=-1))
    elif kind == 3:
        line[4][2] = draw(st.sampled_from([-1.0, float("inf"), "x", None]))
    elif kind == 4:
        line[2] = line[2] + [0]
    else:
        line[4] = line[4][:-1]
    return line


def _resume_argv(run: Path) -> list[str]:
    return ["evolve", "gp", "--resume", str(run), "--backend", "serial"]


def _fresh_copy(work: Path) -> Path:
    run = work / "run"
    if run.exists():
        shutil.rmtree(run)
    shutil.copytree(work / "base", run)
    return run


def _damage(run: Path, draw: st.DrawFn) -> None:
    ckpt = run / "checkpoint" / "checkpoint.json"
    target = draw(st.sampled_from(["checkpoint", "resigned", "config", "journal", "bytes"]))
    if target == "checkpoint":
        data = json.loads(ckpt.read_text())
        original = json.dumps(data, sort_keys=True)
        data = _tamper(data, draw)
        if json.dumps(data, sort_keys=True) == original:
            data = {"format": "other"}
        ckpt.write_text(json.dumps(data))
    elif target == "resigned":
        data = json.loads(ckpt.read_text())
        key, value = draw(st.sampled_from(RESIGNED))
        data[key] = value
        data["content_sha256"] = content_digest(data)
        ckpt.write_text(json.dumps(data))
    elif target == "config":
        path = run / "config.json"
        data = json.loads(path.read_text())
        key = draw(
            st.sampled_from(["seed", "evaluations", "runs", "steps", "layout", "kind", "gp", "arena_seed"])
        )
        group = data["config"]["scene"] if key in ("layout", "arena_seed") else data["config"]
        value = draw(json_values.filter(lambda v: v != (data["seed"] if key == "seed" else group[key])))
        if key == "seed":
            data["seed"] = value
        else:
            group[key] = value
        path.write_text(json.dumps(data))
    elif target == "journal":
        path = run / "checkpoint" / "cache.jsonl"
        lines = path.read_text().splitlines()
        i = draw(st.integers(min_value=0, max_value=len(lines) - 1))
        lines[i] = json.dumps(_journal_damage(json.loads(lines[i]), draw))
        path.write_text("\n".join(lines) + "\n")
    else:
        which = draw(st.sampled_from([ckpt, run / "config.json"]))
        which.write_bytes(
            draw(
                st.one_of(
                    st.binary(max_size=300),
                    st.integers(min_value=1, max_value=100_000).map(lambda k: b"[" * k + b"]" * k),
                    st.just(b"{" + b'"a": 1, ' * 10 + b'"b": ' + b"7" * 5000 + b"}"),
                )
            )
        )


def _same_run(run: Path, work: Path) -> bool:
    """Whether a damaged config.json still reads as the base run's own (say ``"gp": {}``, whose
    missing keys take their defaults): then resuming is legitimate."""
    try:
        return load_config(run) == load_config(work / "base")
    except ValueError:
        return False


def _check_damaged_run(data: st.DataObject, work: Path) -> None:
    run = _fresh_copy(work)
    _damage(run, data.draw)
    if _same_run(run, work):
        return
    assert_refused(_resume_argv(run), work)


@settings(max_examples=1200, **FUZZ)
@given(data=st.data())
def test_tampered_runs_are_refused_on_resume(work: Path, data: st.DataObject) -> None:
    """A resumed run validates its files as strictly as fresh input: a checkpoint edited anywhere
    (the digest), or damaged and re-signed (counts, lengths, fitness values, generator states,
    the journal length), a changed config.json, a journal line out of range (percepts, commands,
    negative counts), and random bytes are each one line, exit 2, and no file changes."""
    _check_damaged_run(data, work)


@pytest.mark.fuzz_extra
@settings(max_examples=2400, **FUZZ)
@given(data=st.data())
def test_tampered_runs_many(work: Path, data: st.DataObject) -> None:
    """The same, with more cases."""
    _check_damaged_run(data, work)


conflicting_options = st.one_of(
    st.integers(min_value=1, max_value=2**32 - 1).map(lambda s: ["--seed", str(s)]),
    st.integers(min_value=1, max_value=10**8)
    .filter(lambda n: n != 150)
    .map(lambda n: ["--evaluations", str(n)]),
    st.integers(min_value=1, max_value=10**8)
    .filter(lambda n: n != 50)
    .map(lambda n: ["--checkpoint-every", str(n)]),
    st.sampled_from(
        [["--budget", "quick"], ["--budget", "paper"], ["--no-relational"], ["--layout", "uniform"]]
    ),
    st.lists(st.sampled_from("01"), min_size=15, max_size=15)
    .map("".join)
    .filter(lambda g: g != PAPER)
    .map(lambda g: ["--layout", g]),
)


@settings(max_examples=800, **FUZZ)
@given(extra=conflicting_options, kind=st.sampled_from(["gp", "nn"]))
def test_resume_refuses_conflicting_options(work: Path, extra: list[str], kind: str) -> None:
    """`--resume DIR` with a run option that differs from the saved run's (seed, layout,
    budget, evaluations, checkpoint interval, function set, kind) is refused in one line."""
    assert_refused(["evolve", kind, "--resume", str(work / "base"), "--backend", "serial", *extra], work)


# ----------------------------------------------------------------- output paths
# {root}: the working directory; afile is a regular file there, adir a directory
BAD_FILE_OUTPUTS = [
    "{root}/afile/{name}",
    "{root}/missing/{name}",
    "/proc/{name}",
    "/dev/null/{name}",
    "{root}/adir",
    "{root}/a\x00{name}",
]
BAD_DIR_OUTPUTS = ["{root}/afile", "{root}/afile/{name}", "/proc/{name}", "/dev/null/{name}"]


def _commands(out: str, kind: str, root: Path) -> list[list[str]]:
    ctl = str(root / "ctl.json")
    if kind == "file":
        return [
            ["mjcf", "-o", out + ".xml"],
            ["record", ctl, "-o", out + ".rrd"],
            ["record", ctl, "-o", str(root / "ok.rrd"), "--screenshot", out + ".png"],
            ["bench", "--quick", "--json", out],
            ["ga", "--budget", "smoke", "-o", str(root / "g"), "--record", out + ".rrd"],
            ["online", "--minutes", "1", "-o", str(root / "o"), "--record", out + ".rrd"],
            [
                "evolve",
                "gp",
                "--budget",
                "smoke",
                "--backend",
                "serial",
                "-o",
                str(root / "e"),
                "--record",
                out + ".rrd",
            ],
        ]
    return [
        ["export-c", "--expr", "[0]", "-o", out],
        ["ga", "--budget", "smoke", "-o", out],
        ["online", "--minutes", "1", "-o", out],
        ["evolve", "gp", "--budget", "smoke", "--backend", "serial", "-o", out],
    ]


names = st.text(
    alphabet=st.characters(blacklist_characters="/\x00", blacklist_categories=["Cs"]), min_size=1, max_size=12
).filter(lambda n: n not in (".", ".."))


@st.composite
def bad_outputs(draw: st.DrawFn) -> tuple[str, str, int]:
    kind = draw(st.sampled_from(["file", "dir"]))
    pattern = draw(st.sampled_from(BAD_FILE_OUTPUTS if kind == "file" else BAD_DIR_OUTPUTS))
    return kind, pattern.replace("{name}", draw(names)), draw(st.integers(min_value=0, max_value=6))


def _check_bad_output(case: tuple[str, str, int], root: Path) -> None:
    kind, pattern, which = case
    out = pattern.replace("{root}", str(root))
    if kind == "file" and out.endswith("/adir"):
        out = str(root / "adir")  # a directory given as the file itself: no suffix appended
        commands = [["mjcf", "-o", out], ["bench", "--quick", "--json", out]]
    else:
        commands = _commands(out, kind, root)
    assert_refused(commands[which % len(commands)], root)


@settings(max_examples=1000, **FUZZ)
@given(case=bad_outputs())
def test_bad_output_paths_are_refused_before_work(work: Path, case: tuple[str, str, int]) -> None:
    """Every output (files, directories, --record, --screenshot, bench --json) is tested by
    creating before any work: a file on the way, a missing directory, /proc, a directory given
    as a file, a NUL byte; each is one line and leaves nothing behind."""
    _check_bad_output(case, work)


@pytest.mark.fuzz_extra
@settings(max_examples=2000, **FUZZ)
@given(case=bad_outputs())
def test_bad_output_paths_many(work: Path, case: tuple[str, str, int]) -> None:
    """The same, with more cases."""
    _check_bad_output(case, work)


# ------------------------------------------------------------------ other text
@st.composite
def bad_texts(draw: st.DrawFn) -> list[str]:
    text = draw(st.text(max_size=30))
    which = draw(st.integers(min_value=0, max_value=5))
    make: list[Callable[[str], list[str]]] = [
        lambda t: ["mjcf", f"--layout={t}?", "-o", "{root}/m.xml"],
        lambda t: ["evaluate", "{ctl}", f"--arena={t}?"],
        lambda t: ["evaluate", "{ctl}", f"--backend={t}?"],
        lambda t: ["ga", f"--weights={t},?", "-o", "{root}/g"],
        lambda t: ["evolve", "gp", f"--budget={t}?", "-o", "{root}/e"],
        lambda t: ["online", f"--layout={t}?", "-o", "{root}/o"],
    ]
    return make[which](text)


@settings(max_examples=1000, **FUZZ)
@given(argv=bad_texts())
def test_bad_text_options_are_refused(work: Path, argv: list[str]) -> None:
    """Bad layouts, arenas, backends, region weights and budgets are one line, writing nothing."""
    assert_refused(_fill(argv, work), work)


# ------------------------------------------------------- settings out of their bounds
# (kind, --set key, lowest, highest, integer): each declared with its range (docs/hardening.md)
BOUNDED: list[tuple[str, str, float, float, bool]] = [
    ("gp", "scene.robot.timestep_s", 1e-5, 0.025, False),
    ("gp", "scene.robot.mass_kg", 1e-6, 1000.0, False),
    ("gp", "scene.robot.wheel_mass_kg", 1e-6, 1000.0, False),
    ("gp", "scene.robot.sensor_cutoff_m", 1e-5, 10.0, False),
    ("gp", "task.step_m", 1e-5, 1.0, False),
    ("gp", "task.area_weight", 0.0, 1e6, False),
    ("gp", "task.collision_penalty", 0.0, 1e6, False),
    ("gp", "scene.arena_config.maze_cell_m", 1e-3, 10.0, False),
    ("gp", "scene.arena_seed", 0, 2**31 - 1, True),
    ("gp", "scene.arena_config.maze_rows", 5, 101, True),
    ("gp", "scene.arena_config.fixed_obstacles", 0, 1000, True),
    ("gp", "scene.arena_config.loose_objects", 0, 1000, True),
    ("gp", "validation_runs", 1, 10_000, True),
    ("gp", "gp.population_size", 2, 100_000, True),
    ("nn", "nn.hidden", 1, 1024, True),
    ("climb", "scene.arena_seed", 0, 2**31 - 1, True),
    ("codesign", "task.area_weight", 0.0, 1e6, False),
]


@st.composite
def out_of_bounds(draw: st.DrawFn) -> list[str]:
    kind, key, lo, hi, integer = draw(st.sampled_from(BOUNDED))
    if integer:
        value = draw(
            st.one_of(
                st.integers(min_value=int(hi) + 1, max_value=10**400),
                st.integers(max_value=int(lo) - 1, min_value=-(10**400)),
            )
        )
        text = str(value)
    else:
        value_f = draw(
            st.one_of(
                st.floats(min_value=hi, exclude_min=True, allow_infinity=False),
                st.floats(max_value=lo, exclude_max=True, allow_infinity=False),
                st.just(float("1e-300")).filter(lambda _: lo > 0),
            )
        )
        text = repr(value_f)
    prefix = ["evolve", kind, "--budget", "smoke", "--backend", "serial", "-o", "{root}/ob"]
    return [*prefix, "--set", f"{key}={text}"]


@settings(max_examples=600, **FUZZ)
@given(argv=out_of_bounds())
def test_settings_out_of_bounds_are_refused(work: Path, argv: list[str]) -> None:
    """A setting outside its declared range (physical ranges for timestep, masses, sizes and
    weights, counts, the maze seed, nn.hidden) is one line before any file is written, for
    every run kind, huge integers included."""
    assert_refused(_fill(argv, work), work)


# ------------------------------------------------------- climb: strict resume
@pytest.fixture(scope="module")
def climb_base(work: Path) -> Path:
    """A finished smoke climb beside the fuzz working directory's files."""
    out = work / "climb_base"
    rc, err = run_cli(["-q", "evolve", "climb", "--budget", "smoke", "--backend", "serial", "-o", str(out)])
    assert rc == 0, err
    return out


climb_conflicts = st.one_of(
    st.integers(min_value=1, max_value=2**32 - 1).map(lambda s: ["--seed", str(s)]),
    st.integers(min_value=1, max_value=10**8)
    .filter(lambda n: n != 150)
    .map(lambda n: ["--evaluations", str(n)]),
    st.integers(min_value=1, max_value=10**8)
    .filter(lambda n: n != 250)
    .map(lambda n: ["--checkpoint-every", str(n)]),
    st.sampled_from(
        [
            ["--budget", "quick"],
            ["--layout", "uniform"],
            ["--fidelity", "planar"],
            ["--no-random-starts"],
            ["--no-hand"],
            ["--start", "{ctl}"],
            ["--search", "strong"],
            ["--protocol", "resampled"],
        ]
    ),
)


@settings(max_examples=300, **FUZZ)
@given(extra=climb_conflicts)
def test_climb_resume_refuses_conflicting_options(work: Path, climb_base: Path, extra: list[str]) -> None:
    """`evolve climb --resume DIR` with an option that differs from the saved climb's (seed,
    evaluations, checkpoint interval, budget, layout, fidelity, starts), or one foreign to a
    climb, is one line and changes no file."""
    argv = ["evolve", "climb", "--resume", str(climb_base), "--backend", "serial", *extra]
    assert_refused(_fill(argv, work), work)


# ------------------------------------------------- outputs checked at their final path
FOLDER_COMMANDS: list[tuple[list[str], tuple[str, ...]]] = [
    (["evolve", "gp", "--budget", "smoke", "--backend", "serial"], ("history.csv", "best_controller.json")),
    (["evolve", "climb", "--budget", "smoke", "--backend", "serial"], ("climbs.csv", "config.json")),
    (["evolve", "codesign", "--budget", "smoke", "--backend", "serial"], ("history.csv", "checkpoint")),
    (["ga", "--budget", "smoke"], ("convergence.png", "summary.md", "history.csv")),
    (["online", "--minutes", "1"], ("result.json", "population.json")),
    (["export-c", "--expr", "[0]"], ("mkalpha_controller.h",)),
]


@st.composite
def blocked_folders(draw: st.DrawFn) -> tuple[list[str], str, str]:
    command, names = draw(st.sampled_from(FOLDER_COMMANDS))
    name = draw(st.sampled_from(names))
    how = draw(st.sampled_from(["dir", "fifo"] if name != "checkpoint" else ["file", "fifo"]))
    return command, name, how


@settings(max_examples=150, **FUZZ)
@given(case=blocked_folders())
def test_output_files_are_checked_at_their_final_path(work: Path, case: tuple[list[str], str, str]) -> None:
    """A directory (or a FIFO) where a command's output file goes inside its folder, or a file
    where the run's checkpoint directory goes, is one line before the work, changing nothing."""
    command, name, how = case
    folder = work / "blocked"
    shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir()
    if how == "dir":
        (folder / name).mkdir()
    elif how == "fifo":
        os.mkfifo(folder / name)
    else:
        (folder / name).write_text("")
    try:
        assert_refused([*command, "-o", str(folder)], work)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
