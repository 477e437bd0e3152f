"""One meaning per option name (README.md, "Command line"): ``--arena`` on ``evolve gp`` is the
scene's arena as ``--set arena=...`` is, ``-q`` works before and after the command, each
``evolve`` kind has its own help, ``--seed`` only where something is drawn at random, and
``mkalpha --help`` lists the commands in pipeline order."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from mkalpha_mj import cli

PIPELINE = ["mjcf", "ga", "evolve", "design", "evaluate", "record", "view", "export-c", "online", "bench"]


def _help(capsys: pytest.CaptureFixture[str], *argv: str) -> str:
    assert cli.main([*argv, "--help"]) == 0
    return capsys.readouterr().out


def test_top_level_help_lists_the_commands_in_pipeline_order(capsys: pytest.CaptureFixture[str]) -> None:
    """mjcf, ga, evolve, design, evaluate, record, view, export-c, online, bench (then the gp tool)."""
    text = _help(capsys)
    listed = re.findall(r"^    (\w[\w-]*)\s", text, re.MULTILINE)
    assert listed == [*PIPELINE, "gp"]


def test_each_evolve_kind_has_its_own_help(capsys: pytest.CaptureFixture[str]) -> None:
    """`evolve --help` lists the kinds; each kind's help shows its own options only: climb's
    --start and --no-hand not in gp's, codesign's --controller not in climb's, gp's
    --protocol not in codesign's; --budget names scale everywhere."""
    top = _help(capsys, "evolve")
    for kind in ("gp", "nn", "climb", "codesign"):
        assert re.search(rf"^    {kind}\s", top, re.MULTILINE), kind
    texts = {kind: _help(capsys, "evolve", kind) for kind in ("gp", "nn", "climb", "codesign")}
    assert "--start" not in texts["gp"] and "--no-hand" not in texts["gp"]
    assert "--controller" not in texts["gp"] and "--controller" not in texts["climb"]
    assert "--protocol" not in texts["codesign"] and "--layout" not in texts["codesign"]
    assert "--start" in texts["climb"] and "--controller" in texts["codesign"]
    assert "--arena" in texts["gp"] and "--arena" in texts["nn"]
    for kind, text in texts.items():
        assert "scale (10,000" in " ".join(text.split()), kind


def _run_config(tmp_path: Path, name: str, *extra: str) -> dict[str, object]:
    out = tmp_path / name
    argv = ["evolve", "gp", "--budget", "smoke", "--evaluations", "60", "--backend", "serial"]
    assert cli.main([*argv, "-q", "--out", str(out), *extra]) == 0
    data = json.loads((out / "config.json").read_text())
    return {"config": data["config"], "seed": data["seed"]}


def test_evolve_gp_arena_is_the_same_as_set_arena(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """`evolve gp --arena box --arena-seed 2` runs in the box, with the very config.json of
    `--set arena=box --set arena_seed=2` (on main --arena was refused); -q after the command
    silences the progress on stderr."""
    by_option = _run_config(tmp_path, "a", "--arena", "box", "--arena-seed", "2")
    assert capsys.readouterr().err == ""
    by_set = _run_config(tmp_path, "b", "--set", "arena=box", "--set", "arena_seed=2")
    assert by_option == by_set
    scene = by_option["config"]["scene"]  # type: ignore[index]
    assert (scene["arena"], scene["arena_seed"]) == ("box", 2)


def test_resume_with_another_arena_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """--resume with an --arena the saved run did not use is refused in one line naming both."""
    _run_config(tmp_path, "a", "--arena", "box")
    capsys.readouterr()
    assert cli.main(["-q", "evolve", "gp", "--resume", str(tmp_path / "a"), "--arena", "maze"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "box" in err[0] and "maze" in err[0], err


@pytest.mark.parametrize(
    "argv",
    [["view", "x.rrd"], ["gp", "table", "[0]"], ["export-c", "--expr", "[0]", "-o", "unused"]],
)
def test_commands_that_draw_nothing_refuse_seed(
    argv: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """view, gp table and export-c offer no --seed (it would do nothing); given one, they say so
    in one line, exit 2, and write nothing (on main, export-c and gp table took it silently)."""
    text = _help(capsys, *argv[: 2 if argv[0] == "gp" else 1])
    assert "--seed" not in text
    assert cli.main([*argv, "--seed", "3"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "takes no --seed" in err[0], err
    assert not Path("unused").exists()


@pytest.mark.parametrize("position", ["before", "after"])
def test_quiet_before_or_after_the_command(
    position: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`mkalpha -q mjcf ...` and `mkalpha mjcf ... -q` both parse and stay quiet (on main the
    second was "unrecognized arguments: -q"); without it the default is not quiet."""
    argv = ["mjcf", "--arena", "box", "-o", str(tmp_path / "s.xml")]
    argv = ["-q", *argv] if position == "before" else [*argv, "-q"]
    args = cli.build_parser().parse_args(argv)
    assert args.quiet is True
    assert cli.build_parser().parse_args(argv[1:] if position == "before" else argv[:-1]).quiet is False
    for command in (["evolve", "climb"], ["evaluate", "c.json"], ["record", "c.json", "-o", "x.rrd"]):
        assert cli.build_parser().parse_args([*command, "-q"]).quiet is True
