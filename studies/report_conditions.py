"""Under which collision rule and physics fidelity a study's numbers were measured, for the report
(:mod:`studies.report`), read from its committed ``config.json`` files.

docs/collision-rule.md, "The two rules": every ``config.json`` without the ``collision_rule`` field
loads as the code default (``TaskConfig.collision_rule``), and a scene without ``fidelity`` as
``Scene.fidelity``; a study's own ``config.json`` names both where it records them. A study's
*variants* are the committed folders whose ``config.json`` gives the same study name (the
conclusive study in the planar and in the wheeled fidelity, docs/decisions.md D12): the claims table
puts each claim's result in the other rule and the other fidelity beside its primary one, and says
``not run`` where no committed variant has those conditions.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from mkalpha_mj.world.config import COLLISION_RULES, FIDELITIES, Scene, TaskConfig
from studies.common.committed import CommittedFiles, read_json_object
from studies.common.contract import OWNER_FILE

__all__ = [
    "DEFAULT_FIDELITY",
    "DEFAULT_RULE",
    "Conditions",
    "conditions",
    "other_conditions",
    "owned_files",
    "study_variants",
]


def _default(cls: type, name: str) -> str:
    return str(next(f.default for f in fields(cls) if f.name == name))


DEFAULT_RULE = _default(TaskConfig, "collision_rule")
"""The rule a ``config.json`` without the field loads as (docs/collision-rule.md)."""
DEFAULT_FIDELITY = _default(Scene, "fidelity")
"""The fidelity a scene without the field loads as."""



def _run_scene(data: dict[str, Any]) -> dict[str, Any] | None:
    """A run's scene settings (its ``config``, flat or with a ``scene``), or ``None`` for a file that
    is not a run's (a study's or the sensor GA's)."""
    cfg = data.get("config")
    if not isinstance(cfg, dict):
        return None
    nested = cfg.get("scene")
    scene: dict[str, Any] = nested if isinstance(nested, dict) else cfg
    return scene if isinstance(scene.get("task"), dict) else None


def file_conditions(data: dict[str, Any]) -> dict[str, tuple[str, bool]]:
    """``{"rule": (value, named), "fidelity": (value, named)}`` of one ``config.json``: the value it
    names (``named``) or, for a run's file without the field, the code default; a field it cannot
    say anything about is left out."""
    out: dict[str, tuple[str, bool]] = {}
    scene = _run_scene(data)
    for key, name, default in (
        ("rule", "collision_rule", DEFAULT_RULE),
        ("fidelity", "fidelity", DEFAULT_FIDELITY),
    ):
        if isinstance(data.get(name), str):
            out[key] = (data[name], True)
        elif scene is not None:
            where = scene["task"] if key == "rule" else scene
            value = where.get(name)
            out[key] = (str(value), True) if isinstance(value, str) else (default, False)
    return out


@dataclass(frozen=True)
class Conditions:
    """The rule and fidelity of one study folder, and where each was read.

    Attributes:
        rule: The collision rule (``onset``, ``blocked``), or the values joined by ``/`` when the
            folder's runs differ.
        fidelity: The physics fidelity (``planar``, ``wheeled``), likewise.
        rule_from: Where the rule was read, in words.
        fidelity_from: Where the fidelity was read, in words.
        extra: Other fidelities the study's ``config.json`` names (``offline_fidelity planar``).
    """

    rule: str
    fidelity: str
    rule_from: str
    fidelity_from: str
    extra: tuple[str, ...] = field(default=())

    def text(self) -> str:
        """``rule `onset`, planar (from ...)``, each field's source given once."""
        more = "".join(f"; {e}" for e in self.extra)
        if self.rule_from == self.fidelity_from:
            return f"rule `{self.rule}`, {self.fidelity} ({self.rule_from}){more}"
        return f"rule `{self.rule}` ({self.rule_from}); {self.fidelity} ({self.fidelity_from}){more}"


def _nested_variants(folder: Path, files: CommittedFiles) -> list[Path]:
    """Sub-folders of ``folder`` that are studies of their own (an :data:`OWNER_FILE` marker)."""
    return [p.parent for p in files.rglob(folder, OWNER_FILE) if p.parent != folder]


def owned_files(folder: Path, files: CommittedFiles, name: str = "config.json") -> list[Path]:
    """The committed ``name`` files under ``folder``, outside checkpoints and outside sub-folders that
    are studies of their own."""
    nested = _nested_variants(folder, files)
    return [
        p
        for p in files.rglob(folder, name)
        if "checkpoint" not in p.parts and not any(n in p.parents for n in nested)
    ]


def _summarise(values: Counter[tuple[str, bool]], default: str, where: str) -> tuple[str, str]:
    if not values:
        return default, "code default: no committed `config.json` records it"
    names = sorted(
        {v for v, _ in values}, key=lambda v: (-sum(n for (x, _), n in values.items() if x == v), v)
    )
    parts = []
    for v in names:
        named, unnamed = values.get((v, True), 0), values.get((v, False), 0)
        if named and unnamed:
            text = f"named in {named} run `config.json`, code default in {unnamed} without the field"
        elif named:
            text = f"named in {named} run `config.json`"
        else:
            text = f"code default; {unnamed} run `config.json` without the field"
        parts.append(f"{v}: {text}" if len(names) > 1 else text)
    return "/".join(names), "; ".join(parts) + where


def conditions(
    folder: Path, files: CommittedFiles, logs: Path | None = None, runs: Path | None = None
) -> Conditions:
    """The rule and fidelity of a study folder: what its own ``config.json`` names, else what the
    runs' ``config.json`` files give (:func:`file_conditions`): its own, or those of ``runs`` for a
    study that tests another study's runs (:attr:`studies.registry.Study.runs_from`)."""
    logs = logs or files.root
    runs = runs or folder
    in_runs = f" in `{runs.relative_to(logs).as_posix()}/`" if runs != folder else ""
    own = read_json_object(folder / "config.json") if files.has(folder / "config.json") else None
    own = own or {}
    top = {k: v for k, v in file_conditions(own).items() if v[1]} if _run_scene(own) is None else {}
    where = f"`{(folder / 'config.json').relative_to(logs).as_posix()}`"
    found: dict[str, Counter[tuple[str, bool]]] = {"rule": Counter(), "fidelity": Counter()}
    if len(top) < 2:
        for path in owned_files(runs, files):
            data = read_json_object(path)
            if data is None or path == folder / "config.json":
                continue
            for key, value in file_conditions(data).items():
                found[key][value] += 1
    result = {}
    for key, default in (("rule", DEFAULT_RULE), ("fidelity", DEFAULT_FIDELITY)):
        result[key] = (top[key][0], where) if key in top else _summarise(found[key], default, in_runs)
    extra = tuple(
        f"{k.replace('_', ' ')} {v}"
        for k, v in sorted(own.items())
        if k.endswith("_fidelity") and isinstance(v, str) and "fidelity" not in top
    )
    return Conditions(
        result["rule"][0], result["fidelity"][0], result["rule"][1], result["fidelity"][1], extra
    )


def study_variants(logs: Path, study: str, files: CommittedFiles) -> list[Path]:
    """The committed folders under ``logs`` whose own ``config.json`` names ``study`` (sorted)."""
    out = []
    for path in files.rglob(logs, "config.json"):
        if "checkpoint" in path.parts:
            continue
        data = read_json_object(path)
        if data is not None and data.get("study") == study:
            out.append(path.parent)
    return sorted(out)


def other_conditions(primary: Conditions) -> tuple[list[tuple[str, str]], list[tuple[str, str]]]:
    """The (rule, fidelity) pairs of the other collision rules at the primary fidelity, and of the
    other fidelities under the primary rule (:data:`COLLISION_RULES`, :data:`FIDELITIES`)."""
    rules = [(r, primary.fidelity) for r in COLLISION_RULES if r != primary.rule]
    fids = [(primary.rule, f) for f in FIDELITIES if f != primary.fidelity]
    return rules, fids
