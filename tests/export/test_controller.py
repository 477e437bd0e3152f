"""Invariants of the C export (docs/decisions.md D15; paper §2 and §4; docs/design.md "GP semantics",
"Controller
file", ``mkalpha export-c``).

Host side: the generated header, compiled by gcc with UBSan, gives exactly
Python's int16 value, table and command for every percept, in both forms; the
comment cannot be broken out of; bad input gets a one-line error and writes
nothing; a MuJoCo episode driven by the C controller is the Python-driven one.
The AVR side is in test_firmware.py.
"""

from __future__ import annotations

import json
import re
import subprocess
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
from helpers.c_batch import (
    FIRMWARE,
    PAPER_COMPLETE,
    PAPER_PARTIAL,
    gp_controller,
    paper_and_edge_trees,
    random_trees,
    unwrapped_value_range,
    write_checklist,
)
from helpers.common import require_tool
from hypothesis import given, settings
from hypothesis import strategies as st

from mkalpha_mj.cli import main
from mkalpha_mj.controllers import files, gp, neural
from mkalpha_mj.export import controller as export_c
from mkalpha_mj.export import header as c_header
from mkalpha_mj.export import host as c_host

UBSAN = ["-fsanitize=undefined", "-fno-sanitize-recover=all"]
STRICT = [
    "-std=c99",
    "-pedantic",
    "-Wall",
    "-Wextra",
    "-Werror",
    "-Wconversion",
    "-Wsign-conversion",
    "-Wshadow",
    "-Wcomment",
]


def _bits(p: int, n: int = 4) -> list[int]:
    return [(p >> k) & 1 for k in range(n)]


def _compile_and_run(gcc: str, src: Path, include: Path, exe: Path, flags: list[str]) -> str:
    """Build a test program with the given flags, run it, insist on silence on stderr."""
    cmd = [gcc, *STRICT, *flags, f"-I{include}", "-o", str(exe), str(src)]
    built = subprocess.run(cmd, capture_output=True, text=True, check=False)
    assert built.returncode == 0, built.stderr[-3000:]
    ran = subprocess.run([str(exe)], capture_output=True, text=True, check=False, timeout=60)
    assert ran.returncode == 0 and ran.stderr == "", f"rc={ran.returncode}: {ran.stderr[-3000:]}"
    return ran.stdout


def _trees_under_test() -> list[gp.Tree]:
    """Paper's trees, edge cases, 1,000 edge-biased random trees and gp's own random trees."""
    trees = paper_and_edge_trees() + random_trees(seed=8, count=1000)
    rng = np.random.default_rng(80)
    for config in (gp.GPConfig(), gp.GPConfig(const_max=gp.CONST_MAX, init_max_depth=6)):
        trees += [gp.random_tree(rng, config, 4, complete=bool(i % 5)) for i in range(100)]
    return trees


# ----------------------------------------------------------------- 1. host equality
@pytest.mark.slow
def test_host_c_equals_python_on_paper_edge_and_random_trees(tmp_path: Path) -> None:
    """Invariant (check 1): for the paper's two trees, 20 edge cases and 1,200 random trees,
    the header built by gcc -O0 and -O2 with UBSan gives gp.evaluate's int16 value, and the
    table form, the expression form and mkalpha_decide (table by default, expression with
    MKALPHA_USE_EXPRESSION) all give value & 3, on all 16 percepts, with no UBSan report.
    The random trees must really hit overflow, shifts by >= 15 and negative values."""
    gcc = require_tool("gcc")
    trees = _trees_under_test()
    assert len(trees) >= 1200
    write_checklist(tmp_path, [gp_controller(t) for t in trees])
    src = FIRMWARE / "test" / "host_check.c"
    builds = {
        "O0-table": ["-O0", *UBSAN],
        "O2-expression": ["-O2", *UBSAN, "-DMKALPHA_USE_EXPRESSION"],
    }
    with ThreadPoolExecutor(max_workers=len(builds)) as pool:
        futures = {
            name: pool.submit(_compile_and_run, gcc, src, tmp_path, tmp_path / name, flags)
            for name, flags in builds.items()
        }
        outputs = {name: f.result() for name, f in futures.items()}

    expected = [gp.values(t, 4).tolist() for t in trees]
    for name, out in outputs.items():
        rows = np.array([line.split() for line in out.splitlines()], dtype=np.int64)
        assert rows.shape == (16 * len(trees), 6), name
        index, percept, value, from_table, from_expr, decide = rows.T
        assert (index == np.repeat(np.arange(len(trees)), 16)).all()
        assert (percept == np.tile(np.arange(16), len(trees))).all()
        want = np.array(expected, dtype=np.int64).ravel()
        mismatch = np.flatnonzero(value != want)
        assert mismatch.size == 0, (
            f"{name}: tree {gp.to_text(trees[index[mismatch[0]]])} percept "
            f"{percept[mismatch[0]]}: C {value[mismatch[0]]} != Python {want[mismatch[0]]}"
        )
        assert (from_table == (want & 3)).all() and (from_expr == (want & 3)).all(), name
        assert (decide == (want & 3)).all(), name

    # the trees exercise the traps: scalar gp.evaluate agrees, and coverage is real
    for t in trees[:60]:
        assert [gp.evaluate(t, _bits(p)) for p in range(16)] == gp.values(t, 4).tolist()
    probes = [[unwrapped_value_range(t, _bits(p)) for p in range(16)] for t in trees]
    overflow = np.mean([any(o for o, _ in pr) for pr in probes])
    big_shift = np.mean([any(s for _, s in pr) for pr in probes])
    negative = np.mean([min(v) < 0 for v in expected])
    assert overflow > 0.1 and big_shift > 0.1 and negative > 0.1, (overflow, big_shift, negative)
    assert any(gp.INT16_MIN in v for v in expected) and any(gp.INT16_MAX in v for v in expected)


def test_paper_trees_through_ctypes_both_forms(tmp_path: Path) -> None:
    """Invariant: load_host_controller (gcc + ctypes, with UBSan) gives the paper's trees'
    tables (Table 2) in both forms; the complete tree's table is the hand-checked one."""
    require_tool("gcc")
    for text in (PAPER_COMPLETE, PAPER_PARTIAL):
        tree = gp.parse(text, 4)
        header = export_c.write_header(gp_controller(tree), tmp_path / str(len(text)))
        for expression in (False, True):
            decide = c_host.load_host_controller(header, expression=expression, sanitize=True)
            assert tuple(decide(p) for p in range(16)) == gp.table(tree, 4)
    # by hand: percept 14 = [1],[2],[3] set: ((1+1)^(1|0)) + ((0^1)^(0+1)) = 3 + 0 = 3 (back)
    assert gp.table(gp.parse(PAPER_COMPLETE, 4), 4)[14] == 3
    assert "".join(map(str, gp.table(gp.parse(PAPER_PARTIAL, 4), 4))) == "0001000000010000"


def test_host_loader_checks_its_input(tmp_path: Path) -> None:
    """Invariant: the ctypes controller rejects percepts outside 0..2^N-1, and a missing or
    broken header is a ValueError, not a crash."""
    require_tool("gcc")
    header = export_c.write_header(files.Controller.from_table([3, 2, 1, 0], "angles:0,180"), tmp_path)
    decide = c_host.load_host_controller(header)
    assert [decide(p) for p in range(4)] == [3, 2, 1, 0]
    with pytest.raises(ValueError, match=r"outside 0\.\.3"):
        decide(4)
    with pytest.raises(ValueError, match="cannot read"):
        c_host.load_host_controller(tmp_path / "missing.h")
    broken = tmp_path / "broken" / c_header.HEADER_NAME
    broken.parent.mkdir()
    broken.write_text("this is not C\n")
    with pytest.raises(ValueError, match="does not compile"):
        c_host.load_host_controller(broken)


def test_header_is_also_valid_cpp(tmp_path: Path) -> None:
    """Invariant: the header compiles as C++ too (the Arduino sketch is C++), both forms."""
    gpp = require_tool("g++")
    export_c.write_header(gp_controller(PAPER_COMPLETE), tmp_path)
    src = tmp_path / "use.cpp"
    src.write_text('#include "mkalpha_controller.h"\nint main() { return mkalpha_decide(14); }\n')
    for extra in ([], ["-DMKALPHA_USE_EXPRESSION"]):
        cmd = [
            gpp,
            "-std=c++11",
            "-pedantic",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-Wconversion",
            *extra,
            f"-I{tmp_path}",
            "-o",
            str(tmp_path / "use"),
            str(src),
        ]
        done = subprocess.run(cmd, capture_output=True, text=True, check=False)
        assert done.returncode == 0, done.stderr
        assert subprocess.run([str(tmp_path / "use")], check=False).returncode == 3


def test_deep_and_leaf_trees(tmp_path: Path) -> None:
    """Invariant: generation is a loop, so a 200-operator chain (Table 3's limit) and a lone
    leaf or constant export and compile like any tree, and equal Python."""
    require_tool("gcc")
    deep = gp.Tree(
        [gp.Node("NOT")] * 100
        + [gp.Node("ADD")] * 100
        + [gp.Node(gp.INPUT, 1)]
        + [gp.Node(gp.CONST, 3)] * 100
    )
    assert deep.n_function_nodes == 200
    for i, tree in enumerate((deep, gp.parse("[2]", 4), gp.parse("3", 4), gp.parse("-1", 4))):
        header = export_c.write_header(gp_controller(tree), tmp_path / f"t{i}")
        decide = c_host.load_host_controller(header, expression=True, sanitize=True)
        assert tuple(decide(p) for p in range(16)) == gp.table(tree, 4)


# ------------------------------------------------------ 4. firmware in the loop
@pytest.mark.parametrize("rule", ["onset", "blocked"])
def test_firmware_in_the_loop_gives_the_python_trajectory(tmp_path: Path, rule: str) -> None:
    """Invariant (check 4): a 600-decision MuJoCo episode (the paper's maze, sensor and
    actuator noise on) driven by the host-compiled C controller, expression form and table
    form, has exactly the trajectory, commands and metrics of the same episode driven by
    Python's gp.command on the tree, under each collision rule (docs/collision-rule.md),
    and equals the fast engine's episode."""
    require_tool("gcc")
    from mkalpha_mj import tasks
    from mkalpha_mj.sim.simulator import Simulator
    from mkalpha_mj.world.config import Scene, TaskConfig
    from mkalpha_mj.world.seeding import episode_seed

    scene = Scene(task=TaskConfig(collision_rule=rule))

    tree = gp.parse(PAPER_COMPLETE, 4)
    header = export_c.write_header(gp_controller(tree), tmp_path)
    drivers = {
        "python": lambda p: gp.command(tree, _bits(p)),
        "c-expression": c_host.load_host_controller(header, expression=True),
        "c-table": c_host.load_host_controller(header),
    }
    runs = {}
    for name, decide in drivers.items():
        env = tasks.explore(scene, seed=3)
        task = env.task
        step = env.reset()
        while not step.last():
            step = env.step(decide(task.percept))
        runs[name] = task.metrics()
    ref = runs["python"]
    assert ref.decisions == 600
    assert len(set(ref.percepts.tolist())) >= 4 and len(set(ref.commands.tolist())) >= 3
    for name, m in runs.items():
        assert np.array_equal(m.trajectory, ref.trajectory), name
        assert np.array_equal(m.commands, ref.commands) and np.array_equal(m.percepts, ref.percepts)
        assert (m.area_cells, m.collisions, m.fitness) == (ref.area_cells, ref.collisions, ref.fitness), name
        assert m.behaviour == ref.behaviour and m.collision_steps == ref.collision_steps, name
    fast = Simulator(scene).run(gp.table(tree, 4), episode_seed(3, "task", 0), full=True)
    assert fast.row() == ref.row() and fast.collision_steps == ref.collision_steps


# --------------------------------------------------------------- structure of the C
def test_expression_c_comes_from_the_nodes_not_the_text() -> None:
    """Invariant: the C body depends only on Tree.nodes: the paper's text with its Unicode
    asterisk, the printed form and a tree built from nodes give one header; every
    statement is a helper call over earlier temporaries, input reads and literals."""
    tree = gp.parse(PAPER_PARTIAL, 4)
    same = gp.Tree(list(tree.nodes))
    variants = [
        gp_controller(tree),
        gp_controller(gp.to_text(tree)),
        gp_controller(same),
    ]
    texts = {c_header.render_header(v) for v in variants}
    assert len(texts) == 1
    statements, result = c_header.c_statements(tree)
    operand = r"(?:n\d+|mkalpha_in\(percepts, [0-7]u\)|\d+|\(-\d+\)|\(-32767-1\))"
    pattern = re.compile(rf"const int16_t n\d+ = mkalpha_[a-z]+\({operand}(?:, {operand})?\);")
    assert all(pattern.fullmatch(s) for s in statements), statements
    assert result == "n0" and len(statements) == tree.n_function_nodes


def test_header_layout_table_and_provenance_are_documented() -> None:
    """Invariant: the comment header names the layout's sensors in bit order, the
    expression, the table and the provenance; the table in C is the Python table."""
    ctl = gp_controller(PAPER_COMPLETE, {"seed": 7, "budget": "smoke"})
    text = c_header.render_header(ctl)
    comment = text[: text.index("*/")]
    for line in (
        "bit 0 = sensor 0: slot 0, 0 deg",
        "bit 3 = sensor 3: slot 13, 312 deg",
        "Layout: 101000010000010",
        'Provenance: {"budget": "smoke", "seed": 7, "version": ',
        "Expression: " + gp.to_text(ctl.tree),
    ):  # type: ignore[arg-type]
        assert line in comment
    table_c = re.search(r"_table\)\[16\] MKALPHA_ROM = \{\s*([\d,\s]+)\};", text)
    assert table_c is not None
    assert tuple(int(x) for x in table_c.group(1).replace(",", " ").split()) == ctl.table
    assert "PROGMEM" in text and "pgm_read_byte" in text and "MKALPHA_USE_EXPRESSION" in text


def _nn_weights(seed: int) -> list[float]:
    """Real weights of the hybrid network (paper §5), from the neural module."""
    w = neural.random_weights(np.random.default_rng(seed), 4, neural.NNConfig())
    return [float(x) for x in w]


def test_table_and_nn_kinds_export_only_the_table(tmp_path: Path) -> None:
    """Invariant: any kind exports as a table (an nn file's table is compiled from its
    weights by the neural module); asking a table-only controller for the expression form
    is a compile-time #error, not a silent fallback."""
    gcc = require_tool("gcc")
    weights = _nn_weights(5)
    cases = {
        "table": ({"kind": "table", "layout": "uniform", "table": [0, 1, 2, 3] * 4}, [0, 1, 2, 3] * 4),
        "nn": (
            {"kind": "nn", "layout": "uniform", "weights": weights, "provenance": {"seed": 5}},
            list(neural.table(weights, 4)),
        ),
    }
    for kind, (data, table) in cases.items():
        ctl = files.controller_from_json(data)
        assert ctl.kind == kind and list(ctl.table) == table
        header = export_c.write_header(ctl, tmp_path / kind)
        assert [c_host.load_host_controller(header)(p) for p in range(16)] == table
        src = tmp_path / kind / "use.c"
        src.write_text('#include "mkalpha_controller.h"\nint main(void) { return 0; }\n')
        done = subprocess.run(
            [
                gcc,
                "-std=c99",
                "-DMKALPHA_USE_EXPRESSION",
                f"-I{src.parent}",
                "-c",
                "-o",
                str(src.with_suffix(".o")),
                str(src),
            ],
            capture_output=True,
            text=True,
            check=False,
        )
        assert done.returncode != 0 and "has only the table" in done.stderr


# ------------------------------------------------------------ 5. generated text is safe
BREAKOUTS = (
    "*/ int evil_breakout = 1; /*",
    "line one\n#error evil_breakout\n */ int evil_breakout;",
    "quote \" and ' and a trailing backslash \\",
    "\\\n*/ int evil_breakout; /* spliced",
    "trigraph ??/\n*/ evil_breakout",
    "nul \x00 bell \x07 escape \x1b[31m cr \r tab \t del \x7f",
    "unicode \u2217/ \u2028 line separator \ufeff evil_breakout",
    "**//**//*/*/ evil_breakout",
)


@given(st.text(max_size=300))
@settings(max_examples=300, deadline=None)
def test_comment_safe_never_leaves_a_comment(text: str) -> None:
    """Invariant (check 5): sanitised text is printable ASCII with no comment delimiter,
    backslash, trigraph start or newline, for any input."""
    safe = c_header.comment_safe(text)
    assert all(0x20 <= ord(c) < 0x7F for c in safe)
    for bad in ("*/", "/*", "\\", "??", "\n", "\r"):
        assert bad not in safe


def test_breakout_attempts_stay_inside_the_comment(tmp_path: Path) -> None:
    """Invariant (check 5): a provenance (given in code or read from a controller-file
    object) that tries to close the comment, splice lines or smuggle code leaves no trace
    in the preprocessed C, the header compiles with -Werror, and the function is
    unchanged."""
    gcc = require_tool("gcc")
    tree = gp.parse(PAPER_COMPLETE, 4)
    clean = c_header.render_header(gp_controller(tree, {"note": "x"}))
    clean_code = clean[clean.index("*/") :]
    for i, evil in enumerate((*BREAKOUTS, "".join(BREAKOUTS))):
        for ctl in (
            gp_controller(tree, {"note": evil}),
            files.controller_from_json(
                {
                    "kind": "gp",
                    "layout": "101000010000010",
                    "expr": PAPER_COMPLETE,
                    "provenance": {"note": evil, evil: [evil]},
                }
            ),
        ):
            text = c_header.render_header(ctl)
            assert text.isascii() and "\r" not in text
            assert text.count("/*") == text.count("*/")
            assert text[text.index("*/") :] == clean_code  # code after the comment unchanged
            directory = export_c.write_header(ctl, tmp_path / f"e{i}").parent
            pre = subprocess.run(
                [gcc, "-std=c99", "-E", "-P", f"-I{directory}", "-"],
                input=f'#include "{c_header.HEADER_NAME}"\n',
                capture_output=True,
                text=True,
                check=True,
            ).stdout
            assert "evil" not in pre and "breakout" not in pre
    decide = c_host.load_host_controller(tmp_path / "e0" / c_header.HEADER_NAME)
    assert tuple(decide(p) for p in range(16)) == gp.table(tree, 4)
    src = tmp_path / "e0" / "strict.c"
    src.write_text('#include "mkalpha_controller.h"\nint main(void) { return 0; }\n')
    done = subprocess.run(
        [gcc, *STRICT, "-Wtrigraphs", f"-I{src.parent}", "-c", "-o", str(tmp_path / "strict.o"), str(src)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr


# --------------------------------------------------------------------- 6. bad input
def _cli(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    rc = main(argv)
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ('{"kind": "lstm", "layout": "101000010000010"}', "unknown controller kind 'lstm'"),
        ("{not json", "not valid JSON"),
        ("[1, 2]", "must hold a JSON object"),
        ('{"kind": "gp", "layout": "101000010000010", "expr": "(([1] + )"}', "expected an operand"),
        ('{"kind": "gp", "layout": "101000010000010", "expr": "([4] + 1)"}', "beyond the sensor count 4"),
        ('{"kind": "gp", "layout": "101000010000010"}', "needs 'expr'"),
        ('{"kind": "gp", "layout": "1111", "expr": "[0]"}', "4 genes, expected 15"),
        ('{"kind": "gp", "expr": "[0]"}', "missing 'layout'"),
        (
            '{"kind": "gp", "layout": "101000010000010", "expr": "[0]", "table": [0]}',
            "expected 16 for 4 sensors",
        ),
        (
            '{"kind": "gp", "layout": "101000010000010", "expr": "[0]", "table": '
            "[0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0]}",
            "does not match the table compiled",
        ),
        ('{"kind": "nn", "layout": "101000010000010", "weights": [0.5]}', "needs 184 weights"),
        ('{"kind": "nn", "layout": "101000010000010", "table": [0]}', "needs 'weights'"),
        (
            '{"kind": "gp", "layout": "101000010000010", "expr": "[0]", "provenance": 3}',
            "'provenance' must be an object",
        ),
        ('{"kind": "table", "layout": "101000010000010", "table": [0, 1]}', "expected 16 for 4 sensors"),
        (
            '{"kind": "table", "layout": "101000010000010", "table": [0,1,2,3,4,0,0,0,0,0,0,0,0,0,0,0]}',
            "entry 4 is 4",
        ),
        (
            '{"kind": "table", "layout": "101000010000010", "table": [0,1,2,3,true,0,0,0,0,0,0,0,0,0,0,0]}',
            "entry 4 is True",
        ),
        ('{"kind": "table", "layout": "101000010000010"}', "needs 'table'"),
    ],
)
def test_bad_controller_file_one_line_nothing_written(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], content: str, message: str
) -> None:
    """Invariant (check 6): an invalid controller file gets exit status 2 and exactly one
    stderr line naming the problem, and the output directory is not even created."""
    path = tmp_path / "controller.json"
    path.write_text(content)
    out_dir = tmp_path / "out"
    rc, out, err = _cli(["export-c", str(path), "-o", str(out_dir)], capsys)
    assert rc == 2 and out == ""
    assert len(err.splitlines()) == 1 and message in err, err
    assert not out_dir.exists()


@pytest.mark.parametrize(
    "argv",
    [
        ["--expr", "(([1] + [3]) ^"],
        ["--expr", "([0] $ [1])"],
        ["--expr", "([2] + 1)", "--layout", "angles:0,180"],
        ["--expr", "[0]", "--layout", "12"],
        ["--expr", ""],
    ],
)
def test_bad_expression_one_line_old_header_kept(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str]
) -> None:
    """Invariant (check 6): an expression that does not parse (or a bad layout) gets exit
    status 2 and one stderr line; an existing header is left byte for byte, and no
    temporary file is left behind."""
    rc, _, _ = _cli(["export-c", "--expr", PAPER_COMPLETE, "-o", str(tmp_path)], capsys)
    assert rc == 0
    header = tmp_path / c_header.HEADER_NAME
    before = header.read_bytes()
    rc, out, err = _cli(["export-c", *argv, "-o", str(tmp_path)], capsys)
    assert rc == 2 and out == "" and len(err.splitlines()) == 1, err
    assert err.startswith("mkalpha export-c: error: ")
    assert header.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == [c_header.HEADER_NAME]


def test_cli_usage_errors_are_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Invariant: no source, both sources, or --layout with a file is exit 2, one line,
    nothing written."""
    path = tmp_path / "c.json"
    path.write_text(json.dumps({"kind": "gp", "layout": "101000010000010", "expr": "[0]"}))
    for name, argv in {
        "a": ["export-c"],
        "b": ["export-c", str(path), "--expr", "[0]"],
        "c": ["export-c", str(path), "--layout", "uniform"],
    }.items():
        try:
            rc = main([*argv, "-o", str(tmp_path / name)])
        except SystemExit as exc:  # argparse's own usage errors
            rc = exc.code  # type: ignore[assignment]
        err = capsys.readouterr().err
        assert rc == 2 and len(err.splitlines()) == 1, (name, err)
        assert not (tmp_path / name).exists()


# ---------------------------------------------------------------------- CLI success
def test_cli_exports_files_of_every_kind(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Invariant: `mkalpha export-c FILE -o DIR` writes DIR/mkalpha_controller.h for kinds gp
    (its optional table checked), nn (weights) and table, and prints the path; the
    header's table is the file's; the --expr form uses the paper's layout by default."""
    tree = gp.parse(PAPER_COMPLETE, 4)
    files = {
        "gp": {
            "kind": "gp",
            "layout": "101000010000010",
            "expr": PAPER_COMPLETE,
            "table": list(gp.table(tree, 4)),
            "provenance": {"seed": 3, "budget": "smoke"},
        },
        "nn": {
            "kind": "nn",
            "layout": "101000010000010",
            "weights": _nn_weights(4),
            "table": list(neural.table(_nn_weights(4), 4)),
            "provenance": {"seed": 4},
        },
        "table": {"kind": "table", "layout": "uniform", "table": [2] * 16},
    }
    for kind, data in files.items():
        path = tmp_path / f"{kind}.json"
        path.write_text(json.dumps(data))
        rc, out, err = _cli(["export-c", str(path), "-o", str(tmp_path / kind)], capsys)
        assert rc == 0 and err == ""
        header = tmp_path / kind / c_header.HEADER_NAME
        assert out.strip() == str(header)
        text = header.read_text()
        assert f"Kind: {kind}" in text
        assert ", ".join(map(str, data["table"])) in text  # type: ignore[arg-type]
    rc, out, _ = _cli(["export-c", "--expr", PAPER_PARTIAL, "-o", str(tmp_path / "e")], capsys)
    assert rc == 0 and "Layout: 101000010000010" in Path(out.strip()).read_text()


def test_export_c_takes_a_controller_or_its_file(tmp_path: Path) -> None:
    """Invariant: export_c() takes a Controller or the path of its controller file, and the
    same controller gives the same header whichever way it came (built in code, read from
    a controller-file object, saved and loaded); a table-only kind has no expression."""
    tree = gp.parse(PAPER_COMPLETE, 4)
    built = gp_controller(tree, {"seed": 1})
    a = export_c.export_c(built, tmp_path / "a").read_text()
    data = {"kind": "gp", "layout": "101000010000010", "expr": PAPER_COMPLETE}
    mapping = files.controller_from_json({**data, "provenance": dict(built.provenance)})
    b = export_c.write_header(mapping, tmp_path / "b").read_text()
    path = files.save_controller(built, tmp_path / "c.json")
    c = export_c.export_c(path, tmp_path / "c").read_text()
    assert a == b == c and '"seed": 1' in a and "Kind: gp" in a
    only_table = files.Controller.from_table(gp.table(tree, 4), "101000010000010")
    table = export_c.export_c(only_table, tmp_path / "t")
    assert "Kind: table" in table.read_text() and "MKALPHA_HAS_EXPRESSION 0" in table.read_text()
    with pytest.raises(ValueError, match="does not exist"):
        export_c.export_c(tmp_path / "missing.json", tmp_path / "d")
    assert not (tmp_path / "d").exists()


def test_controllers_that_cannot_be_exported_write_nothing(tmp_path: Path) -> None:
    """Invariant: a hand-built Controller whose table is not 2^N commands 0..3, whose tree's
    table differs from its table, or whose tree does not match its kind is a one-line
    ValueError, and nothing is written."""
    tree = gp.parse(PAPER_COMPLETE, 4)
    good = gp_controller(tree)
    flipped = tuple(3 - c for c in good.table)
    bad = {
        "4 entries, expected 16": files.Controller("table", good.layout, (0, 1, 2, 3)),
        "entry 0 is 4": files.Controller("table", good.layout, (4,) * 16),
        "disagrees with the tree": files.Controller("gp", good.layout, flipped, tree=tree),
        "exactly for kind 'gp'": files.Controller("table", good.layout, good.table, tree=tree),
        "unknown controller kind": files.Controller("lstm", good.layout, good.table),
    }
    for message, ctl in bad.items():
        with pytest.raises(ValueError, match=message):
            export_c.write_header(ctl, tmp_path / "out")
        assert not (tmp_path / "out").exists()


def test_an_expression_that_is_not_text_is_one_line() -> None:
    """``Controller.from_tree`` takes a tree or an expression's text; anything else (an argument
    parser's empty list, found by the CLI fuzz) is refused with one line, never an AttributeError."""
    from mkalpha_mj.controllers.files import Controller

    for bad in ([], None, 3):
        with pytest.raises(ValueError, match="expression must be a string"):
            Controller.from_tree(bad, "101000010000010")  # type: ignore[arg-type]
