"""Invariants of the ATmega328P firmware (docs/decisions.md D15.2 and D15.3; paper §2 and §4).

Everything here runs the real toolchain: avr-gcc builds the Arduino sketch
(against Debian's Arduino AVR core) and the plain-C firmware through
``firmware/Makefile``; simavr, driven by the libsimavr harness
``firmware/test/sim_harness.c``, runs them with the sensor pins set to each
percept and the H-bridge pins read back; a test firmware evaluates exported
expressions on the emulated AVR itself. Every simavr run is bounded by a
cycle limit and by ``timeout``.
"""

from __future__ import annotations

import itertools
import re
import struct
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import pytest
from helpers.c_batch import (
    FIRMWARE,
    PAPER_COMPLETE,
    PAPER_PARTIAL,
    gp_controller,
    paper_and_edge_trees,
    random_trees,
    write_checklist,
)
from helpers.common import require, require_tool

from mkalpha_mj.controllers import gp
from mkalpha_mj.controllers.files import Controller
from mkalpha_mj.export import controller as export_c
from mkalpha_mj.export import header as c_header
from mkalpha_mj.world.config import RobotConfig

ARDUINO_CORE = Path("/usr/share/arduino/hardware/arduino/avr/cores/arduino/Arduino.h")
FLASH_MAX = 32256  # 32 KB less the 2 KB boot loader (paper §2; boards.txt uno.upload.maximum_size)
SRAM_MAX = 2048
F_CPU = 16_000_000
CYCLES_PER_MS = F_CPU // 1000
SIM_CYCLES = 2_000_000_000  # about 2 minutes of robot time: far more than any run needs
PERCEPTS = [*range(16), 15, 0, 9, 6, 3, 12]  # every percept, then some big transitions


def _config() -> dict[str, int]:
    """The #define values of firmware/mkalpha/mkalpha_config.h (plain integers)."""
    text = (FIRMWARE / "mkalpha" / "mkalpha_config.h").read_text()
    pattern = r"#define (MKALPHA_\w+) (0x[0-9A-Fa-f]+|\d+)u?\b"
    return {m[1]: int(m[2], 0) for m in re.finditer(pattern, text)}


@dataclass(frozen=True)
class Build:
    """One configured build of both firmwares and the harness."""

    root: Path
    main: Path
    sketch: Path
    harness: Path
    make_output: str


@pytest.fixture(scope="module")
def toolchain(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The AVR toolchain, simavr's library and the Arduino core, or skip/fail (CI) naming it."""
    for tool in ("avr-gcc", "avr-g++", "avr-size", "avr-nm", "make", "gcc", "timeout"):
        require_tool(tool)
    require(
        Path("/usr/include/simavr/sim_avr.h").exists(),
        "libsimavr-dev is not installed (make test installs it as root with apt)",
    )
    require(ARDUINO_CORE.exists(), "arduino-core-avr is not installed (apt-get install arduino-core-avr)")
    return tmp_path_factory.mktemp("arduino-core")


def _make(build: Path, core: Path, *targets: str, **variables: str) -> str:
    cmd = [
        "make",
        "-C",
        str(FIRMWARE),
        f"BUILD={build}",
        f"CORE_DIR={core}",
        f"PYTHON={sys.executable}",
        *(f"{k}={v}" for k, v in variables.items()),
        *targets,
    ]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False, timeout=300)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-3000:]
    return done.stdout


def _build(root: Path, core: Path, ctl: Controller, extra: str = "") -> Build:
    header = export_c.write_header(ctl, root / "controller")
    out = _make(
        root / "build", core, "main", "sketch", "size", "harness", CONTROLLER_H=str(header), EXTRA_FLAGS=extra
    )
    b = root / "build"
    return Build(root, b / "main.elf", b / "mkalpha.elf", b / "sim_harness", out)


def _avr_size(elf: Path) -> tuple[int, int]:
    """(flash, static SRAM) from `avr-size -A`: .text + .data, and .data + .bss + .noinit."""
    out = subprocess.run(["avr-size", "-A", str(elf)], capture_output=True, text=True, check=True).stdout
    sizes = {m[1]: int(m[2]) for m in re.finditer(r"^(\.\w+)\s+(\d+)", out, re.MULTILINE)}
    return sizes[".text"] + sizes.get(".data", 0), (
        sizes.get(".data", 0) + sizes.get(".bss", 0) + sizes.get(".noinit", 0)
    )


def test_firmware_constants_mirror_the_simulator() -> None:
    """Invariant: the firmware's decision period, step and turn range (mkalpha_config.h)
    are the simulator's defaults (mkalpha_mj.world.config.TaskConfig), so the robot runs the
    controller under the conditions it was evolved in; each action fits in a period."""
    from mkalpha_mj.world.config import TaskConfig

    cfg, task = _config(), TaskConfig()
    assert cfg["MKALPHA_DECISION_PERIOD_MS"] == round(task.decision_period_s * 1000)
    assert cfg["MKALPHA_STEP_MM"] == round(task.step_m * 1000)
    assert cfg["MKALPHA_TURN_DEG_MIN"] == task.turn_deg_min
    assert cfg["MKALPHA_TURN_DEG_MAX"] == task.turn_deg_max
    step_ms = cfg["MKALPHA_STEP_MM"] * 1000 / cfg["MKALPHA_SPEED_MM_PER_S"]
    turn_ms = cfg["MKALPHA_TURN_DEG_MAX"] * 1000 / cfg["MKALPHA_SPIN_DEG_PER_S"]
    assert max(step_ms, turn_ms) < cfg["MKALPHA_DECISION_PERIOD_MS"]


# ------------------------------------------------------------------------ 2. size
def test_both_firmwares_fit_the_atmega328p(
    toolchain: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Invariant (check 2): the sketch and the plain-C firmware build for atmega328p with the
    table and with the expression form, and avr-size puts each within 32,256 bytes of flash
    and 2,048 of SRAM; the Makefile's SIZE report says the same."""
    ctl = gp_controller(PAPER_COMPLETE)
    figures = {}
    for form, extra in (("table", ""), ("expression", "-DMKALPHA_USE_EXPRESSION")):
        b = _build(tmp_path / form, toolchain, ctl, extra)
        for name, elf in (("main.c", b.main), ("sketch", b.sketch)):
            flash, sram = _avr_size(elf)
            assert 0 < flash <= FLASH_MAX and 0 < sram <= SRAM_MAX, (name, form, flash, sram)
            assert f"SIZE {elf} flash={flash}/{FLASH_MAX} sram={sram}/{SRAM_MAX}" in b.make_output
            figures[f"{name} ({form})"] = (flash, sram)
    with capsys.disabled():
        for key, (flash, sram) in figures.items():
            print(f"\n  avr-size {key}: flash {flash} B, static SRAM {sram} B", end="")
    # the expression form is the larger one: the table is 16 bytes of flash
    assert figures["main.c (expression)"][0] != figures["main.c (table)"][0]


def test_makefile_generates_the_header_from_an_expression(toolchain: Path, tmp_path: Path) -> None:
    """Invariant: without CONTROLLER_H the Makefile runs `mkalpha export-c` for EXPR and
    LAYOUT, and again when they change."""
    build = tmp_path / "build"
    header = build / "gen" / c_header.HEADER_NAME
    _make(build, toolchain, "header", EXPR="([0] + [1])", LAYOUT="uniform")
    assert "Table (percept: command):\n *   0:0 1:1 2:1 3:2" in header.read_text()
    _make(build, toolchain, "header", EXPR="(~[0])", LAYOUT="uniform")
    assert "0:3 1:2 2:3 3:2" in header.read_text()


# --------------------------------------------------------------- 3. the whole robot
def _drive_robot(b: Build, elf: Path, percepts: list[int]) -> list[tuple[int, int, int, int]]:
    """Run the firmware in simavr over the percepts: (percept, command, start, drive cycles)."""
    cmd = ["timeout", "120", str(b.harness), "robot", str(elf), str(SIM_CYCLES), *map(str, percepts)]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    assert done.returncode == 0, f"rc={done.returncode}: {done.stderr[-2000:]}"
    rows = [line.split()[1:] for line in done.stdout.splitlines() if line.startswith("decision")]
    return [(int(p), int(c), int(s), int(d)) for p, c, s, d in rows]


def _check_robot(b: Build, elf: Path, table: tuple[int, ...], percepts: list[int]) -> None:
    cfg = _config()
    rows = _drive_robot(b, elf, percepts)
    assert [p for p, *_ in rows] == percepts
    assert [c for _, c, *_ in rows] == [table[p] for p in percepts], elf.name
    slack = int(1.1 * CYCLES_PER_MS)  # millis() and the 1 ms tick are 1 ms coarse
    period = cfg["MKALPHA_DECISION_PERIOD_MS"] * CYCLES_PER_MS
    starts = [s for *_, s, _ in rows]
    assert all(abs((b2 - a) - period) <= slack for a, b2 in itertools.pairwise(starts))
    step = cfg["MKALPHA_STEP_MM"] * 1000 // cfg["MKALPHA_SPEED_MM_PER_S"] * CYCLES_PER_MS
    turn_lo = cfg["MKALPHA_TURN_DEG_MIN"] * 1000 * CYCLES_PER_MS // cfg["MKALPHA_SPIN_DEG_PER_S"]
    turn_hi = cfg["MKALPHA_TURN_DEG_MAX"] * 1000 * CYCLES_PER_MS // cfg["MKALPHA_SPIN_DEG_PER_S"]
    turns = []
    for _, command, _, drive in rows:
        if command in (0, 3):
            assert abs(drive - step) <= slack, (command, drive, step)
        else:
            assert turn_lo - slack <= drive <= turn_hi + slack, (command, drive)
            turns.append(drive)
    assert len(turns) < 3 or len({t // CYCLES_PER_MS for t in turns}) > 1  # angles are drawn


def test_simavr_firmwares_equal_python_on_all_percepts(toolchain: Path, tmp_path: Path) -> None:
    """Invariant (check 3): in simavr, the plain-C firmware and the Arduino sketch, each with
    the table and with the expression form of the paper's complete tree, and each with
    active-low and active-high sensors, turn every percept on the sensor pins into
    Python's command on the H-bridge pins, one decision per 250 ms period (TaskConfig), driving one
    step (forward/back) or a 10-20 degree turn within it."""
    tree = gp.parse(PAPER_COMPLETE, 4)
    table = gp.table(tree, 4)
    assert set(table) == {0, 1, 2, 3}  # all four motor commands are exercised
    variants = {
        "table": "",
        "expression": "-DMKALPHA_USE_EXPRESSION",
        "active-high": "-DMKALPHA_SENSOR_ACTIVE_LOW=0 -DMKALPHA_USE_EXPRESSION",
    }
    builds = {n: _build(tmp_path / n, toolchain, gp_controller(tree), f) for n, f in variants.items()}
    jobs = [
        (b, elf, PERCEPTS if name == "table" else list(range(16)))
        for name, b in builds.items()
        for elf in (b.main, b.sketch)
    ]
    with ThreadPoolExecutor(max_workers=2) as pool:
        for f in [pool.submit(_check_robot, b, elf, table, ps) for b, elf, ps in jobs]:
            f.result()


def test_simavr_table_controller_other_layout(toolchain: Path, tmp_path: Path) -> None:
    """Invariant (check 3): a table-kind controller (as an nn exports) runs the same way:
    the firmware's commands are the table's, for every percept."""
    table = (3, 2, 1, 0, 0, 1, 2, 3, 1, 1, 2, 2, 0, 3, 0, 3)
    b = _build(tmp_path, toolchain, Controller.from_table(table, "uniform"))
    for elf in (b.main, b.sketch):
        rows = _drive_robot(b, elf, list(range(16)))
        assert [c for _, c, *_ in rows] == list(table)


def test_simavr_six_sensor_robot_equals_python_on_all_64_percepts(toolchain: Path, tmp_path: Path) -> None:
    """Invariant (docs/robots.md): the 12 cm, 6-sensor robot's GP controller, exported, runs in
    both firmwares (sensors 4 and 5 on A0 and A1) as Python's table on every one of the 64
    percepts, table and expression forms."""
    robot = RobotConfig(diameter_m=0.12, sensors=6, sensor_cutoff_m=0.15)
    ctl = Controller.from_tree("((([5] << 1) ^ [4]) + ([0] - [3]))", "111000000000000111", robot=robot)
    assert len(ctl.table) == 64 and set(ctl.table) == {0, 1, 2, 3}
    for name, flags in (("table", ""), ("expression", "-DMKALPHA_USE_EXPRESSION")):
        b = _build(tmp_path / name, toolchain, ctl, flags)
        for elf in (b.main, b.sketch):
            rows = _drive_robot(b, elf, list(range(64)))
            assert [c for _, c, *_ in rows] == list(ctl.table), (name, elf.name)


def test_harness_bounds_every_run(toolchain: Path, tmp_path: Path) -> None:
    """Invariant: the harness fails instead of hanging: past its cycle limit (exit 3), and
    when the firmware stops before deciding (exit 4)."""
    b = _build(tmp_path, toolchain, gp_controller(PAPER_PARTIAL))
    run = subprocess.run(
        ["timeout", "30", str(b.harness), "robot", str(b.main), "100000", "0"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert run.returncode == 3 and "cycle limit" in run.stderr
    checklist = write_checklist(tmp_path / "one", [gp_controller(PAPER_PARTIAL)])
    _make(tmp_path / "one" / "build", toolchain, "expr-check", CHECKLIST=str(checklist))
    stops = tmp_path / "one" / "build" / "expr_check.elf"
    run = subprocess.run(
        ["timeout", "30", str(b.harness), "robot", str(stops), "10000000", "0"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert run.returncode == 4 and "stopped" in run.stderr


# ---------------------------------------------------- 3b. int16 expressions on the AVR
def _run_on_avr(core: Path, work: Path, trees: list[gp.Tree], harness: Path) -> dict[str, list]:
    """Evaluate the trees' exported C on the emulated AVR; the fields of `mk_results`."""
    k = len(trees)
    checklist = write_checklist(work, [gp_controller(t) for t in trees])
    _make(work / "build", core, "expr-check", CHECKLIST=str(checklist))
    elf = work / "build" / "expr_check.elf"
    flash, sram = _avr_size(elf)
    assert flash <= FLASH_MAX and sram <= SRAM_MAX
    nm = subprocess.run(["avr-nm", str(elf)], capture_output=True, text=True, check=True).stdout
    addr = int(re.search(r"^([0-9a-f]+) [BbDd] mk_results$", nm, re.MULTILINE)[1], 16)  # type: ignore[index]
    size = k * 32 + k * 16 * 2 + k * 2 * 3 + 2 + 2
    done = subprocess.run(
        ["timeout", "60", str(harness), "ram", str(elf), "50000000", str(addr - 0x800000), str(size)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    data = bytes.fromhex(
        "".join(line for line in done.stdout.splitlines() if re.fullmatch(r"[0-9a-f]+", line))
    )
    assert len(data) == size
    fields: dict[str, list] = {}
    offset = 0
    for name, fmt, count in (
        ("value", "h", k * 16),
        ("from_table", "B", k * 16),
        ("from_expression", "B", k * 16),
        ("cycles_table", "H", k),
        ("cycles_expression", "H", k),
        ("timer_overhead", "H", 1),
        ("n_percepts", "H", k),
        ("done", "H", 1),
    ):
        fields[name] = list(struct.unpack_from(f"<{count}{fmt}", data, offset))
        offset += struct.calcsize(f"<{count}{fmt}")
    return fields


def test_avr_evaluates_expressions_exactly_like_python(
    toolchain: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Invariant (check 3, the point of the issue): on the emulated ATmega328P (16-bit int),
    the exported int16 value of the paper's two trees, every edge-case tree (overflow,
    -32768, shifts by 15 and more) and 26 random trees equals gp.evaluate for all 16
    percepts, and both forms give value & 3. Also measures cycles per decision."""
    b = _build(tmp_path / "robot", toolchain, gp_controller(PAPER_PARTIAL))
    trees = paper_and_edge_trees() + random_trees(seed=88, count=26, max_ops=80)
    batches = [trees[i : i + 16] for i in range(0, len(trees), 16)]
    worst_table = worst_expr = 0
    for n, batch in enumerate(batches):
        res = _run_on_avr(toolchain, tmp_path / f"batch{n}", batch, b.harness)
        assert res["done"] == [0xBEEF] and res["n_percepts"] == [16] * len(batch)
        for i, tree in enumerate(batch):
            want = gp.values(tree, 4).tolist()
            got = res["value"][i * 16 : (i + 1) * 16]
            assert got == want, f"AVR {got} != Python {want} for {gp.to_text(tree)}"
            assert res["from_table"][i * 16 : (i + 1) * 16] == [v & 3 for v in want]
            assert res["from_expression"][i * 16 : (i + 1) * 16] == [v & 3 for v in want]
        worst_table = max(worst_table, *res["cycles_table"])
        worst_expr = max(worst_expr, *res["cycles_expression"])
        if n == 0:
            paper = res["cycles_expression"][:2]
    with capsys.disabled():
        print(
            f"\n  AVR cycles per decision (call included): table <= {worst_table}; "
            f"expression: paper's complete {paper[0]}, partial {paper[1]}, "
            f"worst of all {worst_expr}",
            end="",
        )
    assert worst_table < 60  # a PROGMEM lookup, not a computation


# ------------------------------------------------------- Arduino's own build tools
def _sketch_size(output: str) -> tuple[int, int]:
    """(flash, SRAM) from the Arduino tools' "Sketch uses N bytes" report."""
    flash = re.search(r"Sketch uses (\d+) bytes", output)
    sram = re.search(r"Global variables use (\d+) bytes", output)
    assert flash and sram, output[-2000:]
    return int(flash[1]), int(sram[1])


def test_the_sketch_builds_with_arduino_builder_as_with_the_plain_recipe(
    toolchain: Path, tmp_path: Path
) -> None:
    """`make arduino-builder` (Debian's arduino-builder, the Arduino IDE's builder, over the
    board's platform.txt) builds the sketch to a .hex, and its flash and SRAM are those the
    plain Makefile recipe gives for the same controller (the recipe copies those flags)."""
    require_tool("arduino-builder")
    header = export_c.write_header(gp_controller(gp.parse("(([0] ^ [1]) + 1)", 4)), tmp_path / "ctl")
    out = _make(tmp_path / "b", toolchain, "arduino-builder", "sketch", CONTROLLER_H=str(header))
    assert (tmp_path / "b" / "arduino-builder" / "mkalpha.ino.hex").is_file()
    flash, sram = _sketch_size(out)
    assert flash <= FLASH_MAX and sram <= SRAM_MAX
    assert (flash, sram) == _avr_size(tmp_path / "b" / "mkalpha.elf")


def test_the_sketch_builds_with_arduino_cli(toolchain: Path, tmp_path: Path) -> None:
    """`make arduino-cli` builds the sketch with arduino-cli, within the ATmega328P's limits.
    arduino-cli is not packaged by Debian and its cores come from the network, so this runs
    only where it is installed with its arduino:avr core (also in CI)."""
    import shutil

    cli = shutil.which("arduino-cli")
    if cli is None:
        pytest.skip("arduino-cli is not installed (not in Debian; see firmware/README.md)")
    cores = subprocess.run([cli, "core", "list"], capture_output=True, text=True, check=False).stdout
    if "arduino:avr" not in cores:
        pytest.skip("arduino-cli has no arduino:avr core (arduino-cli core install arduino:avr)")
    header = export_c.write_header(gp_controller(gp.parse("(([0] ^ [1]) + 1)", 4)), tmp_path / "ctl")
    out = _make(tmp_path / "b", toolchain, "arduino-cli", CONTROLLER_H=str(header))
    flash, sram = _sketch_size(out)
    assert flash <= FLASH_MAX and sram <= SRAM_MAX
