"""Fitting the ecosystem (issue 15): declared dependencies, optional parts, help texts, progress."""

from __future__ import annotations

import re
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _pyproject() -> dict:  # type: ignore[type-arg]
    return tomllib.loads((ROOT / "pyproject.toml").read_text())


def test_directly_imported_packages_are_declared_and_exact_pins_give_a_reason() -> None:
    """labmaze, scipy, dm_env and tqdm (imported by mkalpha_mj) are dependencies of their own;
    ray, deap and the Gymnasium packages are optional extras; every exact pin (==) has a
    comment line above it saying why."""
    project = _pyproject()["project"]
    names = {re.split(r"[<>=\[ ]", d, maxsplit=1)[0] for d in project["dependencies"]}
    assert {"labmaze", "scipy", "dm-env", "tqdm", "mujoco", "dm-control", "rerun-sdk"} <= names
    assert "ray" not in names and "deap" not in names
    extras = project["optional-dependencies"]
    assert any(d.startswith("ray") for d in extras["ray"])
    assert {d.split(">")[0] for d in extras["gym"]} >= {"gymnasium", "shimmy"}
    assert any(d.startswith("rerun-sdk[catalog]") for d in extras["recordings"])
    lines = (ROOT / "pyproject.toml").read_text().splitlines()
    for i, line in enumerate(lines):
        if '==' in line and line.strip().startswith('"') and "[" not in line.split("==")[0]:
            assert lines[i - 1].strip().startswith("#"), f"exact pin without a reason: {line.strip()}"


def test_bench_without_deap_skips_that_figure_with_one_line(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """With deap not importable, the bench's GA figures come without ga_vs_deap (None) and one
    line on stderr says so (on main: a ModuleNotFoundError traceback)."""
    from mkalpha_mj import bench

    monkeypatch.setitem(sys.modules, "deap", None)
    figures = bench.ga_figures(True, lambda _text: None)
    assert figures["ga_vs_deap"] is None
    assert figures["ga_evals_per_s"] is not None and figures["ga_evals_per_s"] > 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "deap is not installed" in err[0]
