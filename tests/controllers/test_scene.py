"""A controller file carries the scene it was made in (mkalpha_mj.controllers.scene,
docs/newcomer.md): runs write the settings off the defaults, evaluate/record/mjcf/export-c
read them back, take --config/--set, and say in one line where an option departs from
the file; files from before the block load and run as they did."""

from __future__ import annotations

import json
from pathlib import Path

import mujoco
import pytest

from mkalpha_mj import cli
from mkalpha_mj.controllers.files import controller_from_json, load_controller
from mkalpha_mj.evaluate.rollout import evaluate_report
from mkalpha_mj.world.config import RobotConfig, Scene

ROOT = Path(__file__).resolve().parents[2]
# 25 mm sensor units keep the 12 cm rim at 15 slots (floor(pi d / l), docs/robots.md), so the
# paper's genome fits it
ROBOT = [
    "--set",
    "robot.diameter_m=0.12",
    "--set",
    "robot.sensor_unit_m=0.025",
    "--set",
    "robot.sensor_cutoff_m=0.15",
]
BIG = {"diameter_m": 0.12, "sensor_unit_m": 0.025, "sensor_cutoff_m": 0.15}
SMOKE = ["evolve", "gp", "--budget", "smoke", "--evaluations", "60", "--backend", "serial"]


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Two smoke GP runs: one with a 12 cm robot and 15 cm sensors, one in the default scene."""
    root = tmp_path_factory.mktemp("scene")
    assert cli.main(["-q", *SMOKE, *ROBOT, "--out", str(root / "big")]) == 0
    assert cli.main(["-q", *SMOKE, "--out", str(root / "plain")]) == 0
    return root


def _big_scene() -> Scene:
    return Scene(robot=RobotConfig(**BIG)).with_decisions(60)


def test_a_run_writes_the_settings_off_the_defaults(runs: Path) -> None:
    """The 12 cm run's file holds them under "scene" (on main it held none), and they rebuild
    the run's scene exactly (its digest); the default run's file has no block at all."""
    data = json.loads((runs / "big" / "best_controller.json").read_text())
    assert data["scene"] == {"robot": BIG}
    controller = load_controller(runs / "big" / "best_controller.json")
    assert controller.made_in() == _big_scene()
    assert "scene" not in json.loads((runs / "plain" / "best_controller.json").read_text())
    assert load_controller(runs / "plain" / "best_controller.json").made_in() == Scene().with_decisions(60)


def test_evaluate_runs_the_robot_the_controller_was_made_for(
    runs: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`mkalpha evaluate FILE` gives the metrics of the 12 cm robot with 15 cm sensors, not of
    the default robot (what main ran, silently), and says nothing on stderr."""
    path = runs / "big" / "best_controller.json"
    argv = ["-q", "evaluate", str(path), "--runs", "2", "--steps", "80", "--backend", "serial", "--json"]
    assert cli.main(argv) == 0
    captured = capsys.readouterr()
    assert captured.err == ""
    got = json.loads(captured.out)
    controller = load_controller(path)
    want = evaluate_report(controller, _big_scene().with_decisions(80), 2, "serial")
    default = evaluate_report(controller, Scene().with_decisions(80), 2, "serial")
    assert got["runs"] == want["runs"]
    assert want["runs"] != default["runs"]  # the robot matters to these episodes


def test_an_option_off_the_file_is_one_line_naming_both(
    runs: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """--arena box for a maze controller runs in the box and says so in one line naming both;
    --set robot.sensor_cutoff_m=0.1 likewise (another diameter is another slot count, which the
    file's genome refuses: docs/robots.md); --config of the run's own config.json restates the
    scene and says nothing."""
    path = str(runs / "big" / "best_controller.json")
    base = ["-q", "evaluate", path, "--runs", "1", "--steps", "10", "--backend", "serial"]
    assert cli.main([*base, "--arena", "box"]) == 0
    captured = capsys.readouterr()
    (line,) = captured.err.strip().splitlines()
    assert "--arena box" in line and "maze" in line
    assert "in box" in captured.out
    off = "robot.diameter_m=0.12, robot.sensor_unit_m=0.025, robot.sensor_cutoff_m=0.15"
    assert f"scene off the defaults: {off}" in captured.out
    assert cli.main([*base, "--set", "robot.sensor_cutoff_m=0.1"]) == 0
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "robot.sensor_cutoff_m" in line and "0.15" in line and "0.1" in line
    assert cli.main([*base, "--config", str(runs / "big" / "config.json")]) == 0
    assert capsys.readouterr().err == ""


def test_config_of_a_run_gives_an_old_file_its_scene(runs: Path, tmp_path: Path) -> None:
    """A file of the 12 cm run stripped of its block (as written before the block existed)
    still loads; it cannot say its scene (its digest does not match the default robot), so
    evaluate runs the defaults with a one-line note; --config RUN/config.json restores the run's
    scene and its results."""
    data = json.loads((runs / "big" / "best_controller.json").read_text())
    del data["scene"]
    old = tmp_path / "old.json"
    old.write_text(json.dumps(data))
    assert load_controller(old).made_in() is None
    out = {}
    for name, extra in (("bare", []), ("config", ["--config", str(runs / "big" / "config.json")])):
        argv = ["-q", "evaluate", str(old), "--runs", "1", "--steps", "40", "--backend", "serial", "--json"]
        import contextlib
        import io

        err, printed = io.StringIO(), io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(printed):
            assert cli.main([*argv, *extra]) == 0
        out[name] = (json.loads(printed.getvalue())["runs"], err.getvalue().strip().splitlines())
    assert len(out["bare"][1]) == 1 and "does not record" in out["bare"][1][0]
    assert out["config"][1] == []
    want = evaluate_report(load_controller(old), _big_scene().with_decisions(40), 1, "serial")
    assert out["config"][0] == want["runs"] != out["bare"][0]


def test_every_committed_controller_file_still_loads_and_knows_its_scene() -> None:
    """All committed controller files load unchanged; each one's scene rebuilds from its
    provenance to its recorded digest (a climb's fidelity found by the digest)."""
    paths = sorted((ROOT / "logs").rglob("best_controller.json"))
    assert len(paths) > 100
    for path in paths:
        controller = load_controller(path)
        scene = controller.made_in()
        assert scene is not None, path
        assert "scene" not in controller.provenance or scene.key == controller.provenance["scene"]


def test_mjcf_and_export_c_read_the_scene(runs: Path, tmp_path: Path) -> None:
    """mjcf --controller builds the 12 cm robot (its shell's radius 6 cm) at the file's
    layout; export-c names the settings in the header's comment (and not for the default run,
    whose header is the one main wrote)."""
    big = str(runs / "big" / "best_controller.json")
    assert cli.main(["-q", "mjcf", "--controller", big, "-o", str(tmp_path / "s.xml")]) == 0
    model = mujoco.MjModel.from_xml_path(str(tmp_path / "s.xml"))
    body = model.body("mkalpha").id
    radii = [model.geom_size[i][0] for i in range(model.ngeom) if model.geom_bodyid[i] == body]
    assert max(radii) == pytest.approx(0.06, abs=0.003)
    assert cli.main(["-q", "export-c", big, "-o", str(tmp_path / "c")]) == 0
    header = (tmp_path / "c" / "mkalpha_controller.h").read_text()
    assert "robot.diameter_m=0.12" in header and "robot.sensor_cutoff_m=0.15" in header
    plain = str(runs / "plain" / "best_controller.json")
    assert cli.main(["-q", "export-c", plain, "-o", str(tmp_path / "p")]) == 0
    assert "Scene" not in (tmp_path / "p" / "mkalpha_controller.h").read_text()


@pytest.mark.parametrize(
    ("block", "match"),
    [
        ([1], "'scene' must be an object"),
        ({"wheels": {}}, "'scene' has 'wheels'"),
        ({"robot": {"diameter_m": "big"}}, "diameter_m"),
        ({"robot": {**BIG, "sensor_cutoff_m": 0.2}}, "does not give the scene of its provenance"),
    ],
)
def test_a_bad_scene_block_is_one_line(runs: Path, block: object, match: str) -> None:
    """A block that is not an object, names an unknown group, has a bad value, or contradicts
    the file's own digest is refused in one ValueError line naming the file."""
    data = json.loads((runs / "big" / "best_controller.json").read_text())
    data["scene"] = block
    with pytest.raises(ValueError, match=match) as caught:
        controller_from_json(data, "ctl.json")
    assert str(caught.value).startswith("ctl.json: ") and "\n" not in str(caught.value)


def test_record_takes_the_scene_and_set(
    runs: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """record accepts --set (on main "unrecognized arguments"): restating the file's robot
    says nothing, another robot says so in one line; both record."""
    path = str(runs / "big" / "best_controller.json")
    base = ["-q", "record", path, "--steps", "5"]
    assert cli.main([*base, "--set", "robot.diameter_m=0.12", "-o", str(tmp_path / "a.rrd")]) == 0
    assert capsys.readouterr().err == ""
    assert cli.main([*base, "--set", "robot.sensor_cutoff_m=0.1", "-o", str(tmp_path / "b.rrd")]) == 0
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "robot.sensor_cutoff_m" in line and "0.15" in line
    assert (tmp_path / "a.rrd").is_file() and (tmp_path / "b.rrd").is_file()
