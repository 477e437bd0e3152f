"""Robots other than MKalpha (docs/robots.md): the slot count from the diameter, N-sensor genomes,
tables, trees, networks and C, one key name per robot setting, and a 12 cm, 6-sensor robot
through the pipeline at smoke size."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from helpers.common import require_tool

from mkalpha_mj.cli import main
from mkalpha_mj.controllers import neural
from mkalpha_mj.controllers.files import Controller, controller_from_json, load_controller
from mkalpha_mj.evolve.controllers.config import EvolutionConfig
from mkalpha_mj.evolve.sensors.config import SensorGAConfig
from mkalpha_mj.export import controller as export_c
from mkalpha_mj.export.host import load_host_controller
from mkalpha_mj.util.overrides import apply_sets
from mkalpha_mj.world.config import RobotConfig, Scene
from mkalpha_mj.world.layout import n_slots

WIDE = RobotConfig(diameter_m=0.12, sensors=6, sensor_cutoff_m=0.15)
"""The second robot of docs/robots.md: 12 cm, 6 sensors, 15 cm sensor range."""
WIDE_GENOME = "111000000000000111"
WIDE_SETS = [
    *("--set", "robot.diameter_m=0.12"),
    *("--set", "robot.sensors=6"),
    *("--set", "robot.sensor_cutoff_m=0.15"),
]


@pytest.mark.parametrize(
    ("diameter_m", "unit_m", "slots"),
    [(0.10, 0.02, 15), (0.12, 0.02, 18), (0.11, 0.02, 17), (0.20, 0.03, 20), (0.10, 0.01, 31)],
)
def test_slots_from_diameter_by_hand(diameter_m: float, unit_m: float, slots: int) -> None:
    """slots = floor(pi d / l) (§3): 15.7 -> 15, 18.8 -> 18, 17.3 -> 17, 20.9 -> 20, 31.4 -> 31."""
    assert n_slots(diameter_m, unit_m) == slots == math.floor(math.pi * diameter_m / unit_m)
    assert RobotConfig(diameter_m=diameter_m, sensor_unit_m=unit_m).n_slots == slots
    assert n_slots(0.07, 0.02) == 10  # 10.996: floor, not round


def _robot(n: int) -> RobotConfig:
    return RobotConfig(sensors=n)


@pytest.mark.parametrize("n", [1, 4, 6, 8])
def test_n_sensor_genome_table_tree_and_network(n: int) -> None:
    """A genome of n ones on MKalpha's 15 slots gives n sensors; its GP tree reads [0]..[n-1]
    and makes a 2^n-entry table, [n] is refused; the network has n inputs and a 2^n table."""
    genome = "1" * n + "0" * (15 - n)
    scene = Scene(genome, robot=_robot(n))
    assert scene.sensor_layout.n_sensors == n and scene.sensor_layout.slots == tuple(range(n))
    expr = f"([{n - 1}] + ([0] << 1))"
    ctl = Controller.from_tree(expr, genome, robot=_robot(n))
    assert len(ctl.table) == 2**n
    want = [(((p >> (n - 1)) & 1) + ((p & 1) << 1)) & 3 for p in range(2**n)]
    assert list(ctl.table) == want
    with pytest.raises(ValueError, match=rf"input index \[{n}\]"):
        Controller.from_tree(f"[{n}]", genome, robot=_robot(n))
    rng = np.random.default_rng(n)
    weights = rng.normal(size=neural.n_weights(n))
    nn = Controller.from_weights(weights, genome, robot=_robot(n))
    assert len(nn.table) == 2**n and neural.n_weights(n) == n * 20 + 20 + 20 * 4 + 4
    # the file round-trips, carrying its robot when it is not MKalpha
    data = json.loads(json.dumps(nn.to_json()))
    assert ("robot" in data.get("scene", {})) == (n != 4)
    assert controller_from_json(data) == nn


@pytest.mark.parametrize("n", [1, 4, 6, 8])
def test_n_sensor_c_export_matches_python_on_the_host(n: int, tmp_path: Path) -> None:
    """The exported header (table and expression forms) gives Python's command for all 2^n percepts."""
    require_tool("gcc")
    genome = "1" * n + "0" * (15 - n)
    expr = f"(([{n - 1}] ^ [0]) + ({n - 1} - [{n // 2}]))"
    ctl = Controller.from_tree(expr, genome, robot=_robot(n))
    header = export_c.write_header(ctl, tmp_path)
    text = header.read_text()
    assert f"#define MKALPHA_N_SENSORS {n}\n" in text and f"#define MKALPHA_N_PERCEPTS {2**n}\n" in text
    for expression in (False, True):
        decide = load_host_controller(header, expression=expression)
        assert [decide(p) for p in range(2**n)] == list(ctl.table)


def test_one_key_name_for_the_robot_in_ga_and_evolve() -> None:
    """The same --set keys set the robot in the sensor GA and in a controller evolution."""
    sets = ["robot.diameter_m=0.12", "robot.sensor_unit_m=0.02", "robot.sensors=6"]
    ga = apply_sets(SensorGAConfig(), sets)
    ev = apply_sets(EvolutionConfig(), [*sets, f"layout={WIDE_GENOME}"])
    assert ga.n_slots == ev.scene.robot.n_slots == 18
    assert ga.max_sensors == ev.scene.robot.sensors == 6
    # the GA's committed files keep their flat names, and read back the same
    assert SensorGAConfig.from_json(ga.to_json()) == ga
    assert apply_sets(SensorGAConfig(), ["robot_diameter_m=0.12"]).n_slots == 18


def test_bad_robot_settings_are_one_line() -> None:
    """A ninth sensor, and a genome of the wrong length (both lengths named), are refused."""
    with pytest.raises(ValueError, match=r"^sensors=9 is more than 8, the most a uint8_t percept holds$"):
        RobotConfig(sensors=9)
    with pytest.raises(ValueError, match=r"genome '101000010000010' has 15 genes, expected 18 \(one per"):
        Scene("101000010000010", robot=WIDE)
    with pytest.raises(ValueError, match=r"robot\.mass_kg"):
        apply_sets(SensorGAConfig(), ["robot.mass_kg=1"])
    with pytest.raises(ValueError, match=r"sensors=8 do not fit the 6 slots of a 0.1 m rim"):
        RobotConfig(sensor_unit_m=0.05, sensors=8)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["ga", "--budget", "smoke", "--set", "robot.sensors=9"], "max_sensors=9 is outside 1..8"),
        (["evolve", "gp", "--budget", "smoke", "--set", "robot.sensors=9"], "sensors=9 is more than 8"),
        (
            ["evolve", "gp", "--budget", "smoke", "--layout", WIDE_GENOME],
            "genome '111000000000000111' has 18 genes, expected 15",
        ),
        (
            ["export-c", "--expr", "[5]", "--layout", "111111000000000"],
            "has 6 sensors; the robot carries at most 4",
        ),
        (
            ["export-c", "--expr", "[8]", "--layout", "111111111000000", "--set", "robot.sensors=8"],
            "9 sensors, more than max_sensors=8",
        ),
    ],
)
def test_cli_refuses_bad_robots_in_one_line(
    argv: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Exit 2, one line naming the value, nothing written."""
    out = tmp_path / "out"
    assert main(["-q", *argv, "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err and not out.exists()


def test_a_12_cm_six_sensor_robot_through_the_pipeline(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """ga gives an 18-slot genome; evolve gp runs on it; evaluate and record run its file;
    export-c of it matches Python on all 64 percepts; mjcf writes 6 rangefinders at the slots'
    angles."""
    ga = tmp_path / "ga"
    assert main(["-q", "ga", "--budget", "smoke", *WIDE_SETS[:4], "-o", str(ga)]) == 0
    genomes = re.findall(r"\b[01]{18}\b", (ga / "best_layout.json").read_text())
    assert genomes and all(len(g) == 18 and 1 <= g.count("1") <= 6 for g in genomes)
    run = tmp_path / "gp"
    argv = ["-q", "evolve", "gp", "--budget", "smoke", "--layout", WIDE_GENOME, *WIDE_SETS, "-o", str(run)]
    assert main(argv) == 0
    ctl = load_controller(run / "best_controller.json")
    assert ctl.robot == WIDE and ctl.layout.n_slots == 18 and len(ctl.table) == 64
    capsys.readouterr()
    evaluate = ["-q", "evaluate", str(run / "best_controller.json"), "--runs", "1", "--steps", "20", "--json"]
    assert main([*evaluate, "--backend", "serial"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["failed_episodes"] == 0
    rrd = tmp_path / "wide.rrd"
    assert main(["-q", "record", str(run / "best_controller.json"), "--steps", "20", "-o", str(rrd)]) == 0
    assert rrd.stat().st_size > 0
    require_tool("gcc")
    assert main(["-q", "export-c", str(run / "best_controller.json"), "-o", str(tmp_path / "c")]) == 0
    expr_c = tmp_path / "expr"
    expr_argv = ["-q", "export-c", "--expr", "[5]", "--layout", WIDE_GENOME, *WIDE_SETS[:4]]
    expr_argv += ["-o", str(expr_c)]
    assert main(expr_argv) == 0 and "MKALPHA_N_SENSORS 6" in (expr_c / "mkalpha_controller.h").read_text()
    decide = load_host_controller(tmp_path / "c" / "mkalpha_controller.h")
    assert [decide(p) for p in range(64)] == list(ctl.table)
    xml = tmp_path / "scene.xml"
    assert main(["-q", "mjcf", "--layout", WIDE_GENOME, *WIDE_SETS, "-o", str(xml)]) == 0
    text = xml.read_text()
    assert len(re.findall(r"<rangefinder [^>]*cutoff=\"0.15\"", text)) == 6
    for k, deg in enumerate((0, 20, 40, 300, 320, 340)):
        pos = re.search(rf'<site name="ir{k}_site"[^>]* pos="([^"]+)"', text)
        assert pos is not None
        x, y, _ = (float(v) for v in pos[1].split())
        assert math.isclose(math.degrees(math.atan2(y, x)) % 360, deg, abs_tol=1e-4)
        assert math.isclose(math.hypot(x, y), 0.06, abs_tol=1e-6)


@pytest.mark.parametrize(
    ("robot", "message"),
    [
        ("x", "robot is a group of settings, got x"),
        ({"diameter_m": "big"}, "robot.diameter_m must be a number, got 'big'"),
        ({"diameter_m": 0.12, "sensors": 6, "foo": 1}, "unknown key 'foo'"),
        ({"diameter_m": 0.12, "sensors": 2}, "has 6 sensors; the robot carries at most 2 (robot.sensors)"),
        ({"sensors": 6}, "genome '111000000000000111' has 18 genes, expected 15 (one per slot)"),
    ],
)
def test_a_controller_files_robot_is_validated(robot: object, message: str) -> None:
    """A controller file's robot (its ``scene`` block's) is checked like a config, and its
    genome against that robot."""
    data = {"kind": "table", "layout": WIDE_GENOME, "table": [0] * 64, "scene": {"robot": robot}}
    with pytest.raises(ValueError) as exc:
        controller_from_json(data, "f.json")
    assert str(exc.value).startswith("f.json: ") and message in str(exc.value)
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize(
    "argv",
    [
        ["online", "--minutes", "1", "--arena", "box"],
        ["evolve", "climb", "--budget", "smoke", "--backend", "serial"],
    ],
)
def test_online_and_climb_run_the_second_robot(argv: list[str], tmp_path: Path) -> None:
    """The on-line baseline and the table climb take the same --layout and robot keys, and
    their controller file carries the robot."""
    out = tmp_path / "run"
    assert main(["-q", *argv, "--layout", WIDE_GENOME, *WIDE_SETS, "-o", str(out)]) == 0
    ctl = load_controller(out / "best_controller.json")
    assert ctl.robot == WIDE and len(ctl.table) == 64


def test_the_dm_control_task_takes_the_second_robot() -> None:
    """``tasks.load`` builds the 12 cm robot's scene: 6 range observations up to its 15 cm range,
    and its steps run."""
    from mkalpha_mj import tasks

    env = tasks.load("mkalpha", "explore_box", {"random": 0, "layout": WIDE_GENOME, "robot_config": WIDE})
    spec = env.observation_spec()["ranges"]
    assert spec.shape == (6,) and spec.maximum == pytest.approx(0.15)
    step = env.reset()
    for _ in range(3):
        step = env.step(np.array([0]))
    ranges = step.observation["ranges"]
    assert ranges.shape == (6,) and np.isfinite(ranges).all()


def test_committed_flat_ga_config_loads_as_before() -> None:
    """A committed sensor-GA config.json (the flat robot_diameter_m, sensor_size_m, max_sensors)
    reads back, through --config, to MKalpha's 15 slots and 4 sensors."""
    from mkalpha_mj.util.overrides import apply_options

    path = Path(__file__).resolve().parents[2] / "logs" / "ga_sensor_layout" / "paper_weights_literal"
    config, seed = apply_options(SensorGAConfig(), 7, str(path / "config.json"), [], seed_given=False)
    saved = json.loads((path / "config.json").read_text())
    assert config == SensorGAConfig.from_json(saved["config"]) and seed == saved["seed"]
    assert config.n_slots == 15 and config.max_sensors == 4
    assert config.to_json() == saved["config"]


def test_design_writes_the_second_robots_controller(tmp_path: Path) -> None:
    """``mkalpha design`` over the 18 slots of the 12 cm robot (1 sensor, smoke size) writes a
    controller file that carries the robot and reads back for it."""
    out = tmp_path / "design"
    argv = ["-q", "design", "--budget", "smoke", "--sensors", "1", *WIDE_SETS]
    assert main([*argv, "--set", f"layout={WIDE_GENOME}", "-o", str(out)]) == 0
    ctl = load_controller(out / "best_controller.json")
    assert ctl.robot == WIDE and ctl.layout.n_slots == 18 and ctl.layout.n_sensors == 1
