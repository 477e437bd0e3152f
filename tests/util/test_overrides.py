"""``--config FILE`` and ``--set KEY=VALUE`` (mkalpha_mj/util/overrides.py, docs/decisions.md D6).

The invariants: a file's tree and each ``--set`` reach the run's ``config.json`` in the
stated order (options and preset, then ``--config``, then ``--set``); a run's own
``config.json`` given back as ``--config`` reproduces the run byte for byte; every bad key,
value or file is exit 2 with one stderr line naming it, before any file is written; a
resume refuses overrides that change its saved config. All through ``cli.main`` in-process.
"""

from __future__ import annotations

import contextlib
import io
import json
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from mkalpha_mj import cli
from mkalpha_mj.evolve.climb import config as climb_config
from mkalpha_mj.evolve.climb import run as climb_run
from mkalpha_mj.evolve.codesign import config as codesign_config
from mkalpha_mj.evolve.codesign import run as codesign
from mkalpha_mj.evolve.controllers import run as controller_run
from mkalpha_mj.evolve.controllers.config import EvolutionConfig
from mkalpha_mj.evolve.loop.files import CheckpointError
from mkalpha_mj.evolve.online.config import OnlineConfig
from mkalpha_mj.evolve.sensors.config import SensorGAConfig
from mkalpha_mj.util.overrides import apply_sets, apply_tree, first_difference, read_tree

ROOT = Path(__file__).resolve().parents[2]
SMOKE_GP = ["-q", "evolve", "gp", "--budget", "smoke", "--backend", "serial"]


def _quiet_main(argv: list[str]) -> int:
    with contextlib.redirect_stderr(io.StringIO()), contextlib.redirect_stdout(io.StringIO()):
        return cli.main(argv)


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished smoke GP run (seed 3, serial backend)."""
    out = tmp_path_factory.mktemp("override") / "base"
    assert _quiet_main([*SMOKE_GP, "--seed", "3", "-o", str(out)]) == 0
    return out


def _saved(out: Path) -> dict:
    return json.loads((out / "config.json").read_text())


# ------------------------------------------------------------------------ reaching the run
def test_file_then_set_reach_the_run_in_order(tmp_path: Path) -> None:
    """A partial TOML tree overrides the command's options and preset, and --set overrides
    the file: each value lands in config.json with its field's type (20 -> 20.0). The scene's
    keys may be given flat (``[task]``, ``task.collision_penalty``: the form of config.json
    before the scene was nested) and land in the nested ``scene``."""
    toml = tmp_path / "run.toml"
    toml.write_text(
        "evaluations = 100  # beats --evaluations 150\n"
        "[task]\ncollision_penalty = 15\narea_weight = 2\n"
        "[planar]\nlateral_damping = 150\n"
    )
    out = tmp_path / "run"
    argv = [*SMOKE_GP, "--fidelity", "planar", "--evaluations", "150", "--config", str(toml)]
    argv += ["--set", "task.collision_penalty=20", "--set", "gp.relational=false", "-o", str(out)]
    assert _quiet_main(argv) == 0
    saved = _saved(out)
    config = saved["config"]
    assert config["evaluations"] == 100 and config["budget"] == "smoke" and saved["seed"] == 0
    scene = config["scene"]
    penalty = scene["task"]["collision_penalty"]
    assert penalty == 20.0 and isinstance(penalty, float)
    assert scene["task"]["area_weight"] == 2.0 and config["gp"]["relational"] is False
    assert scene["planar"]["lateral_damping"] == 150.0 and scene["fidelity"] == "planar"
    assert "task" not in config and "fidelity" not in config
    assert controller_run.load_config(out)[0].scene.task.collision_penalty == 20.0


def test_scene_keys_nested_or_flat_are_one_setting() -> None:
    """``scene.task.x``, and ``task.x`` (its flat alias), set the same field; ``layout=`` and
    ``fidelity=`` reach the scene; a later --set wins across the two spellings, a file that
    gives one key both ways is refused."""
    base = EvolutionConfig.preset("gp", "smoke")
    nested = apply_sets(base, ["scene.task.collision_penalty=20", "scene.layout=uniform"])
    flat = apply_sets(base, ["task.collision_penalty=20", "layout=uniform"])
    assert nested == flat and flat.scene.task.collision_penalty == 20.0 and flat.scene.layout == "uniform"
    assert apply_sets(base, ["fidelity=planar"]).scene.fidelity == "planar"
    assert apply_sets(base, ["layout=uniform", "scene.layout=101000010000010"]) == base
    assert apply_tree(base, {"scene": {"arena": "box"}, "task": {"area_weight": 2}}, "t").scene.arena == "box"
    with pytest.raises(ValueError, match=r"t: layout is given twice, as layout and scene\.layout"):
        apply_tree(base, {"scene": {"layout": "uniform"}, "layout": "uniform"}, "t")
    with pytest.raises(ValueError, match=r"unknown key 'fidelty' in the config \(did you mean 'fidelity'"):
        apply_sets(base, ["fidelty=planar"])


def test_a_runs_config_json_reruns_it(tmp_path: Path) -> None:
    """`evolve gp --config RUN/config.json -o NEW` (default budget quick) re-runs the saved
    config with its seed: the golden smoke run's (tests/golden/gp_smoke, docs/decisions.md D6.8
    reference) config.json, history.csv and best_controller.json come back byte for byte."""
    golden = ROOT / "tests" / "golden" / "gp_smoke"
    again = tmp_path / "again"
    argv = ["-q", "evolve", "gp", "--backend", "serial", "--config", str(golden / "config.json")]
    assert _quiet_main([*argv, "-o", str(again)]) == 0
    for name in ("config.json", "history.csv", "best_controller.json"):
        assert (again / name).read_bytes() == (golden / name).read_bytes(), name


def test_seed_given_beats_the_files_seed(tmp_path: Path) -> None:
    """A run's config.json gives its seed unless --seed is given (sensor GA, JSON wrapper)."""
    first, second = tmp_path / "a", tmp_path / "b"
    ga = ["-q", "ga", "--budget", "smoke", "--variant", "literal", "--evaluations", "1000"]
    assert _quiet_main([*ga, "--seed", "4", "-o", str(first)]) == 0
    again = ["-q", "ga", "--config", str(first / "config.json"), "--seed", "5", "-o", str(second)]
    assert _quiet_main(again) == 0
    a, b = _saved(first), _saved(second)
    assert a["seed"] == 4 and b["seed"] == 5 and a["config"] == b["config"]
    assert a["config"]["variants"] == ["literal"] and a["config"]["evaluations"] == 1000


def test_online_and_codesign_take_sets(tmp_path: Path) -> None:
    """`online` and `evolve codesign` apply --set to their own configs; the --set values are
    validated together (20 evaluations with a population of 10)."""
    online = tmp_path / "online"
    assert _quiet_main(["-q", "online", "--set", "minutes=1", "--set", "arena=box", "-o", str(online)]) == 0
    assert _saved(online)["config"]["minutes"] == 1 and _saved(online)["config"]["scene"]["arena"] == "box"
    design = tmp_path / "design"
    argv = ["-q", "evolve", "codesign", "--budget", "smoke", "--backend", "serial", "--set", "evaluations=20"]
    argv += ["--set", "gp.population_size=10", "--set", "runs=1", "--set", "steps=10"]
    argv += ["--set", "controller=gp", "-o", str(design)]
    assert _quiet_main(argv) == 0
    config = codesign.load_codesign(design)[0]
    assert (config.runs, config.steps, config.scene.task.decisions, config.controller) == (1, 10, 10, "gp")
    assert config.gp.population_size == 10


def _config_class(meta: dict) -> type:
    if meta.get("kind") == "codesign":
        return codesign_config.CodesignConfig
    if "starts" in meta:
        return climb_config.ClimbConfig
    if "life_seed" in meta:
        return OnlineConfig
    if "derived" in meta:
        return SensorGAConfig
    return EvolutionConfig


def test_every_committed_config_json_reads_back_equal() -> None:
    """Every run's config.json under logs/, read as --config over the defaults, gives the
    config its own loader gives, which writes the same "config" back (no key unknown,
    no type changed): a run made before the scene was nested (its scene's keys at the top
    level) in that flat form, ``legacy_json``."""
    files = [p for p in sorted((ROOT / "logs").rglob("config.json")) if "config" in json.loads(p.read_text())]
    assert len(files) > 50
    for path in files:
        meta = json.loads(path.read_text())
        cls = _config_class(meta)
        tree, seed = read_tree(path)
        config = apply_tree(cls(), tree, f"--config {path}")
        assert seed == meta["seed"], path
        flat = "scene" not in meta["config"] and hasattr(config, "legacy_json")
        written = config.legacy_json() if flat else config.to_json()
        assert json.loads(json.dumps(written)) == meta["config"], path
        if cls is EvolutionConfig:
            assert config == controller_run.load_config(path.parent)[0], path
        elif cls is climb_config.ClimbConfig:
            assert config == climb_run.load_climb(path.parent)[0], path
        elif cls is codesign_config.CodesignConfig:
            assert config == codesign.load_codesign(path.parent)[0], path
        elif cls is SensorGAConfig:
            assert config == SensorGAConfig.from_json(meta["config"]), path


def test_committed_checkpoints_match_the_config_read_back() -> None:
    """A checkpoint committed before the scene was nested is accepted for the config read from
    its run's (flat) config.json: the fingerprint is of the flat form, so it still resumes. The
    fixture is the wheeled conclusive run gp_uniform seed 2 as committed at 4500 evaluations
    (``tests/golden/flat_checkpoint``: its config.json and checkpoint.json, the cache left out)."""
    from mkalpha_mj.evolve.loop.checkpoint import run_digest
    from mkalpha_mj.evolve.loop.files import read_checkpoint

    for run in (ROOT / "tests" / "golden" / "flat_checkpoint",):
        config, seed = controller_run.load_config(run)
        digest = run_digest(config.loop(), seed, controller_run.run_fingerprint(config))
        assert read_checkpoint(run / "checkpoint" / "checkpoint.json", digest)["evaluations"] > 0
        other = run_digest(config.loop(), seed + 1, controller_run.run_fingerprint(config))
        with pytest.raises(CheckpointError, match="another config or seed"):
            read_checkpoint(run / "checkpoint" / "checkpoint.json", other)


# ------------------------------------------------------------------------------ bad input
def _write(tmp_path: Path, name: str, text: str) -> str:
    path = tmp_path / name
    path.write_text(text)
    return str(path)


BAD = [
    (
        ["--set", "task.collison_penalty=20"],
        "--set task.collison_penalty=20: unknown key 'collison_penalty' in task "
        "(did you mean 'collision_penalty'?)",
    ),
    (["--set", "zzz=1"], "unknown key 'zzz' in the config (choose from kind, budget, evaluations,"),
    (["--set", "runs=ten"], "--set runs=ten: runs must be an integer, got 'ten'"),
    (["--set", "runs=1_000"], "runs must be an integer, got '1_000'"),
    (["--set", "gp.relational=yes"], "gp.relational must be true or false, got 'yes'"),
    (["--set", "task.collision_penalty=nan"], "task.collision_penalty must be a number, got 'nan'"),
    (["--set", "task=3"], "task is a group of settings; set one of its keys (decisions,"),
    (["--set", "runs.x=1"], "runs is a single setting, it has no key 'x'"),
    (["--set", "runs"], "--set runs: give KEY=VALUE"),
    (["--set", "task.decisions=30"], "task.decisions is set from other settings (it is 60 here)"),
    (
        ["--set", "task.collision_penalty=-1"],
        "--set task.collision_penalty=-1: collision_penalty must be >= 0, got -1.0",
    ),
    (["--set", "evaluations=10"], "smaller than the population"),
    (["--set", "kind=nn"], "kind nn conflicts with the command's evolve gp"),
    (["--config", "{tmp}/missing.toml"], "--config file {tmp}/missing.toml does not exist"),
    (["--config", "{tmp}/x.yaml"], "x.yaml: give a .toml or .json file"),
    (["--config", "{tmp}/syntax.toml"], "syntax.toml: line 3, column 21: Invalid value"),
    (["--config", "{tmp}/syntax.json"], "syntax.json: line 2, column 32: Expecting value"),
    (["--config", "{tmp}/list.json"], "list.json: the file must hold a table of settings, got list"),
    (["--config", "{tmp}/typed.toml"], "typed.toml: runs must be an integer, got '3'"),
    (["--config", "{tmp}/unknown.toml"], "unknown.toml: unknown key 'collison_penalty' in task"),
    (["--config", "{tmp}/group.json"], "group.json: task is a group of settings, got 3"),
    (["--config", "{tmp}/seed.json"], "seed.json: seed -1 is not an integer in 0..4294967295"),
    (["--config", "{tmp}/huge.toml"], "huge.toml: not valid TOML (Exceeds the limit"),
    (["--config", "{tmp}/deep.json"], "deep.json: nested too deeply"),
]


@pytest.mark.parametrize(("extra", "message"), BAD)
def test_bad_overrides_are_one_line(
    extra: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Each bad key, value or file: exit 2, one stderr line naming it, nothing written."""
    _write(tmp_path, "x.yaml", "runs: 3\n")
    _write(tmp_path, "syntax.toml", "runs = 3\n[task]\ncollision_penalty = \n")
    _write(tmp_path, "syntax.json", '{"runs": 3,\n "task": {"collision_penalty": }}')
    _write(tmp_path, "list.json", "[1, 2]")
    _write(tmp_path, "typed.toml", 'runs = "3"\n')
    _write(tmp_path, "unknown.toml", "[task]\ncollison_penalty = 20\n")
    _write(tmp_path, "group.json", '{"task": 3}')
    _write(tmp_path, "seed.json", '{"config": {"runs": 3}, "seed": -1}')
    _write(tmp_path, "huge.toml", "runs = " + "9" * 5000 + "\n")
    _write(tmp_path, "deep.json", "[" * 100_000)
    extra = [a.replace("{tmp}", str(tmp_path)) for a in extra]
    out = tmp_path / "out"
    assert cli.main([*SMOKE_GP, *extra, "-o", str(out)]) == 2
    captured = capsys.readouterr()
    assert captured.err.count("\n") == 1 and captured.out == ""
    assert captured.err.startswith("mkalpha evolve: error: ")
    assert message.replace("{tmp}", str(tmp_path)) in captured.err
    assert not out.exists()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["ga", "--budget", "smoke", "--set", "points=1,2,3"], "points must be 4 numbers, got '1,2,3'"),
        (["ga", "--budget", "smoke", "--set", "variants=literal,nope"], "unknown variant 'nope'"),
        (["online", "--set", "gp.population_size=40"], "gp.population_size is set from other settings"),
        (["online", "--set", "arena=kitchen"], "unknown arena 'kitchen'"),
        (["evolve", "codesign", "--set", "layout=uniform"], "cannot be set: co-design evolves the layout"),
        (["evolve", "climb", "--set", "random_starts=no"], "random_starts must be true or false"),
        (["evolve", "nn", "--set", "nn.hidden=0"], "hidden must be an integer of at least 1, got 0"),
    ],
)
def test_every_run_command_checks_its_overrides(
    argv: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """ga, online, evolve codesign|climb|nn read --set against their own configs."""
    out = tmp_path / "out"
    full = ["-q", *argv, "-o", str(out)] + (["--backend", "serial"] if argv[0] == "evolve" else [])
    assert cli.main(full) == 2
    captured = capsys.readouterr()
    assert captured.err.count("\n") == 1 and message in captured.err, captured.err
    assert not out.exists()


# --------------------------------------------------------------------------------- resume
def test_resume_refuses_overrides_that_change_the_run(
    smoke_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """--resume with --set or --config changing the saved config or seed is one line and
    changes nothing; one restating the saved config (its own config.json) is accepted."""
    before = {p: p.read_bytes() for p in smoke_run.rglob("*") if p.is_file()}
    resume = ["-q", "evolve", "gp", "--backend", "serial", "--resume", str(smoke_run)]
    seed_file = _write(tmp_path, "seed.json", '{"config": {"runs": 2}, "seed": 9}')
    for extra, message in [
        (
            ["--set", "task.collision_penalty=20"],
            "--set changes scene.task.collision_penalty from the saved 10.0 to 20.0",
        ),
        (["--set", "kind=nn"], "--set changes kind from the saved gp to nn"),
        (["--config", seed_file], "--config gives seed 9, the saved run's is 3"),
    ]:
        assert cli.main([*resume, *extra]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and message in err, err
    assert {p: p.read_bytes() for p in smoke_run.rglob("*") if p.is_file()} == before
    assert cli.main([*resume, "--config", str(smoke_run / "config.json"), "--set", "runs=2"]) == 0
    assert (smoke_run / "best_controller.json").read_bytes() == before[smoke_run / "best_controller.json"]


# ------------------------------------------------------------------------ the module alone
@dataclass(frozen=True)
class _Inner:
    rate: float = 0.5
    on: bool = True

    def __post_init__(self) -> None:
        if not 0 <= self.rate <= 1:
            raise ValueError(f"rate must be in [0, 1], got {self.rate}")


@dataclass(frozen=True)
class _Outer:
    name: str = "a"
    count: int = 1
    weights: tuple[float, ...] = (1.0,)
    inner: _Inner = field(default_factory=_Inner)


def test_any_frozen_dataclass_tree() -> None:
    """Generic over dataclasses: typed parsing, nested replace, the nested __post_init__ run,
    later --set winning, and first_difference naming the dotted key."""
    got = apply_sets(_Outer(), ["inner.rate=0.25", "weights=1,2.5", "name=b,c", "count=2", "count=3"])
    assert got == _Outer(name="b,c", count=3, weights=(1.0, 2.5), inner=_Inner(rate=0.25))
    assert apply_sets(_Outer(), ["weights="]).weights == ()
    assert apply_tree(_Outer(), {"inner": {"on": False, "rate": 1}}, "t").inner == _Inner(1.0, False)
    with pytest.raises(ValueError, match=r"^--set inner.rate=2: rate must be in \[0, 1\], got 2.0$"):
        apply_sets(_Outer(), ["inner.rate=2"])
    with pytest.raises(ValueError, match="weights must be a list of numbers, got 'x'"):
        apply_sets(_Outer(), ["weights=x"])
    with pytest.raises(ValueError, match=r"t: count must be an integer, got True"):
        apply_tree(_Outer(), {"count": True}, "t")
    assert first_difference(_Outer(), got) == ("name", "a", "b,c")
    assert first_difference(_Outer(), _Outer(inner=_Inner(on=False))) == ("inner.on", True, False)
    assert first_difference(got, got) is None


def test_options_apply_in_order_and_a_resume_only_restates(tmp_path: Path) -> None:
    """apply_options: the file, then each --set (the later wins), the file's seed unless one
    was given; check_restated: overrides that restate a saved config pass, one that changes a
    setting or the seed is one line naming it."""
    from mkalpha_mj.util.overrides import apply_options, check_restated

    run = _write(tmp_path, "run.json", '{"config": {"count": 5, "name": "f"}, "seed": 9}')
    assert apply_options(_Outer(), 1, run, ["count=6"], seed_given=False) == (_Outer("f", 6), 9)
    assert apply_options(_Outer(), 1, run, [], seed_given=True) == (_Outer("f", 5), 1)
    assert apply_options(_Outer(), 1, None, [], seed_given=False) == (_Outer(), 1)
    saved = _Outer("f", 5)
    check_restated(saved, 9, run, ["name=f"], seed_given=False, where="w")
    with pytest.raises(ValueError, match=r"^w: --config/--set changes count from the saved 5 to 6; "):
        check_restated(saved, 9, run, ["count=6"], seed_given=False, where="w")
    with pytest.raises(ValueError, match=r"^w: --config gives seed 9, the saved run's is 2$"):
        check_restated(saved, 2, run, [], seed_given=False, where="w")
