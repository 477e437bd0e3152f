"""``--config FILE`` and ``--set KEY=VALUE``: a run config's tree from a file, and dotted overrides.

A run config (``EvolutionConfig``, ``ClimbConfig``, ``CodesignConfig``, ``OnlineConfig``,
``SensorGAConfig``) is a frozen dataclass whose fields are ``int``, ``float``, ``bool``,
``str``, tuples of those, or nested frozen dataclasses (``EvolutionConfig.task``). Its
*tree* is the same shape as nested mappings: what its ``config.json`` holds under
``"config"``. Here, for any such dataclass:

* :func:`read_tree` reads a (possibly partial) tree from a TOML or JSON file, bare or in
  the ``{"config": {...}, "seed": N, ...}`` wrapper of a run's ``config.json``;
* :func:`apply_tree` puts a tree onto a config with :func:`dataclasses.replace`, so that
  every dataclass's own ``__post_init__`` validates the result;
* :func:`apply_sets` does the same for ``KEY=VALUE`` texts, each value parsed as the type
  of its field (``true``/``false`` for a bool, comma-separated items for a tuple);
* :func:`apply_options` applies a command's ``--config`` and ``--set`` in that order, and
  picks the run's seed;
* :func:`first_difference` names the first setting in which two configs differ, and
  :func:`check_restated` refuses the overrides of a resumed run that change its saved config.

A config class may name, in a ``FLAT_GROUPS`` class attribute, nested groups whose keys are
also accepted at its own top level: ``EvolutionConfig.FLAT_GROUPS = ("scene",)``, so that
``--set task.collision_penalty=20`` means ``scene.task.collision_penalty`` and a run's flat
``config.json`` from before the scene was nested reads as the nested tree.

A config class may also name, in a ``KEY_ALIASES`` class attribute, dotted keys that stand for
its own fields: ``SensorGAConfig.KEY_ALIASES = {"robot.diameter_m": "robot_diameter_m", ...}``,
so that a robot's settings have one spelling, ``robot.diameter_m``, for every command (its
committed files keep their flat names; docs/robots.md).

Every failure is one ``ValueError`` line naming the bad key or value.
"""

from __future__ import annotations

import dataclasses
import difflib
import json
import math
import os
import re
import tomllib
import typing
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, TypeVar

from mkalpha_mj.util.safe_io import SEED_MAX, read_text_file, short, short_path

__all__ = [
    "CONFIG_FILE_MAX_BYTES",
    "apply_options",
    "apply_sets",
    "apply_tree",
    "check_restated",
    "first_difference",
    "read_tree",
]

T = TypeVar("T")
CONFIG_FILE_MAX_BYTES = 1 << 20
"""Largest ``--config`` file read."""
_INT = re.compile(r"[+-]?[0-9]{1,30}")
_FLOAT = re.compile(r"[+-]?([0-9]{1,30}(\.[0-9]{0,30})?|\.[0-9]{1,30})([eE][+-]?[0-9]{1,3})?")
_TOML_AT = re.compile(r"^(.*) \(at line (\d+), column (\d+)\)$")
_KIND = {int: "an integer", float: "a number", bool: "true or false", str: "a string"}


def read_tree(path: str | os.PathLike[str]) -> tuple[dict[str, Any], int | None]:
    """The config tree of a ``.toml`` or ``.json`` file, and the seed of a run's ``config.json``.

    A mapping with a ``"config"`` mapping in it is a run's ``config.json``: its tree is that
    mapping, its ``seed`` (if any) is returned, and its other keys (``version``, the run's
    derived records) are left alone. Anything else is the bare tree.

    Raises:
        ValueError: ``--config FILE: ...``: unreadable, not TOML/JSON (with the line), not a table.
    """
    where = f"--config {short_path(path)}"
    text = read_text_file(path, CONFIG_FILE_MAX_BYTES, "--config file")
    suffix = Path(path).suffix.lower()
    if suffix == ".toml":
        try:
            data: Any = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            found = _TOML_AT.match(str(exc))
            detail = f"line {found[2]}, column {found[3]}: {found[1]}" if found else str(exc)
            raise ValueError(f"{where}: {detail}") from None
        except RecursionError:
            raise ValueError(f"{where}: nested too deeply") from None
        except (ValueError, OverflowError) as exc:  # an integer past Python's digit limit
            raise ValueError(f"{where}: not valid TOML ({short(str(exc), 60)})") from None
    elif suffix == ".json":
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ValueError(f"{where}: line {exc.lineno}, column {exc.colno}: {exc.msg}") from None
        except RecursionError:
            raise ValueError(f"{where}: nested too deeply") from None
        except (ValueError, OverflowError) as exc:  # an integer past Python's digit limit
            raise ValueError(f"{where}: not valid JSON ({short(str(exc), 60)})") from None
    else:
        raise ValueError(f"{where}: give a .toml or .json file")
    if not isinstance(data, dict):
        raise ValueError(f"{where}: the file must hold a table of settings, got {type(data).__name__}")
    if not isinstance(data.get("config"), dict):
        return data, None
    seed = data.get("seed")
    if seed is not None and (
        isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= SEED_MAX
    ):
        raise ValueError(f"{where}: seed {short(seed)} is not an integer in 0..{SEED_MAX}")
    return data["config"], seed


def apply_tree(config: T, tree: Mapping[str, Any], where: str) -> T:
    """``config`` with every setting of ``tree`` replaced (``where`` starts each error).

    Raises:
        ValueError: An unknown key, a value of the wrong type, or one its dataclass refuses.
    """
    leaves: dict[tuple[str, ...], Any] = {}
    result = _replace(config, tree, (), where, leaves)
    _check_kept(result, leaves, where)
    return result


def apply_sets(config: T, sets: Sequence[str]) -> T:
    """``config`` with each ``KEY=VALUE`` applied (a later one wins), all validated together.

    Raises:
        ValueError: ``--set KEY=VALUE: ...`` naming the bad key or value.
    """
    tree: dict[str, Any] = {}
    for text in sets:
        where = f"--set {short(text, 80)}"
        key, eq, value = text.partition("=")
        if not eq:
            raise ValueError(f"{where}: give KEY=VALUE, e.g. task.collision_penalty=20")
        given = tuple(key.strip().split("."))
        kind, path = _field_type(config, given, where)
        node = tree
        for name in path[:-1]:
            node = node.setdefault(name, {})
        node[path[-1]] = _parse_text(value.strip(), kind, ".".join(given), where)
    if not tree:
        return config
    return apply_tree(config, tree, "--set " + " --set ".join(short(s, 80) for s in sets))


def first_difference(a: Any, b: Any, prefix: str = "") -> tuple[str, Any, Any] | None:
    """The dotted key and both values of the first setting in which configs ``a`` and ``b``
    differ (fields in order, nested ones depth first), or ``None`` when they are equal."""
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if dataclasses.is_dataclass(x) and dataclasses.is_dataclass(y):
            found = first_difference(x, y, f"{prefix}{f.name}.")
            if found is not None:
                return found
        elif x != y:
            return f"{prefix}{f.name}", x, y
    return None


def apply_options(
    config: T, seed: int, config_file: str | None, sets: Sequence[str], *, seed_given: bool
) -> tuple[T, int]:
    """``config`` with ``--config FILE`` (``config_file``) then each ``--set`` applied, and the
    run's seed: a run's own ``config.json`` gives its seed unless one was given (``seed_given``).

    Raises:
        ValueError: As :func:`read_tree`, :func:`apply_tree` and :func:`apply_sets`.
    """
    if config_file is not None:
        tree, file_seed = read_tree(config_file)
        config = apply_tree(config, tree, f"--config {short_path(config_file)}")
        if file_seed is not None and not seed_given:
            seed = file_seed
    return apply_sets(config, sets), seed


def check_restated(
    saved: T,
    saved_seed: int,
    config_file: str | None,
    sets: Sequence[str],
    *,
    seed_given: bool,
    where: str,
) -> None:
    """Refuse ``--config``/``--set`` that change a saved run's config or seed (a resumed run
    keeps its own); ones that only restate them pass. ``where`` starts the error.

    Raises:
        ValueError: One line naming the first changed setting, or the other seed.
    """
    config, seed = apply_options(saved, saved_seed, config_file, sets, seed_given=seed_given)
    given = (
        "--config/--set"
        if config_file is not None and sets
        else ("--config" if config_file is not None else "--set")
    )
    found = first_difference(saved, config)
    if found is not None:
        key, old, new = found
        raise ValueError(
            f"{where}: {given} changes {key} from the saved {short(old)} to {short(new)}; "
            "a resumed run keeps its saved config"
        )
    if seed != saved_seed:
        raise ValueError(f"{where}: --config gives seed {seed}, the saved run's is {saved_seed}")


# ------------------------------------------------------------------------------- walking
def _fields(node: Any) -> dict[str, Any]:
    """The settable fields of a dataclass instance, name -> resolved type."""
    hints = typing.get_type_hints(type(node))
    return {f.name: hints[f.name] for f in dataclasses.fields(node) if f.init}


def _aliases(node: Any) -> Mapping[str, str]:
    """The dotted keys that stand for ``node``'s own fields (``KEY_ALIASES``)."""
    return dict(getattr(type(node), "KEY_ALIASES", {}))


def _unaliased(node: Any, tree: Mapping[str, Any], where: str) -> Mapping[str, Any]:
    """``tree`` with each aliased key (``robot.diameter_m``, given nested or dotted) under the
    field it stands for."""
    aliases = _aliases(node)
    if not aliases:
        return tree
    out: dict[str, Any] = {}
    for name, value in tree.items():
        pairs: list[tuple[str, Any]] = [(str(name), value)]
        prefix = f"{name}."
        if isinstance(value, Mapping) and any(a.startswith(prefix) for a in aliases):
            pairs = [(f"{name}.{k}", v) for k, v in value.items()]
        for key, v in pairs:
            if key not in aliases and "." in key:
                raise _unknown(key, node, (), where)
            target = aliases.get(key, key)
            if target in out:
                raise ValueError(f"{where}: {key} is given twice (it is {target})")
            out[target] = v
    return out


def _flat_groups(node: Any) -> tuple[str, ...]:
    """The nested groups whose keys ``node`` also takes at its own level (``FLAT_GROUPS``)."""
    return tuple(getattr(type(node), "FLAT_GROUPS", ()))


def _flat_group_of(node: Any, name: str) -> str | None:
    """The flat group of ``node`` that has a key ``name`` (not one of ``node``'s own), or None."""
    if name in _fields(node):
        return None
    for group in _flat_groups(node):
        if name in _fields(getattr(node, group)):
            return group
    return None


def _nested(node: Any, tree: Mapping[str, Any], where: str) -> tuple[Mapping[str, Any], set[str]]:
    """``tree`` with the keys of ``node``'s flat groups moved into their groups, and the groups
    given only so (their keys are named in messages as given, ``task.x`` not ``scene.task.x``)."""
    if not _flat_groups(node):
        return tree, set()
    out: dict[str, Any] = {}
    moved: dict[str, dict[str, Any]] = {}
    for name, value in tree.items():
        group = _flat_group_of(node, str(name))
        if group is None:
            out[name] = value
        else:
            moved.setdefault(group, {})[name] = value
    for group, sub in moved.items():
        given = out.get(group, {})
        if not isinstance(given, Mapping):
            raise ValueError(f"{where}: {group} is a group of settings, got {short(given)}")
        both = sorted(set(given) & set(sub))
        if both:
            raise ValueError(f"{where}: {both[0]} is given twice, as {both[0]} and {group}.{both[0]}")
        out[group] = {**given, **sub}
    return out, {g for g in moved if g not in tree}


def _unknown(name: str, node: Any, at: tuple[str, ...], where: str) -> ValueError:
    names = [*_aliases(node), *(n for n in _fields(node) if n not in _aliases(node).values())]
    for group in _flat_groups(node):
        names += [n for n in _fields(getattr(node, group)) if n not in names]
    group = ".".join(at) or "the config"
    close = difflib.get_close_matches(name, names, n=1)
    hint = f"did you mean {close[0]!r}?" if close else f"choose from {', '.join(names)}"
    return ValueError(f"{where}: unknown key {_shown(name)} in {group} ({hint})")


def _field_type(config: Any, path: tuple[str, ...], where: str) -> tuple[Any, tuple[str, ...]]:
    """The type of the field at ``path`` (a leaf: not a nested dataclass), and its full path
    (a flat group's key, ``task.decisions``, is ``scene.task.decisions``)."""
    alias = _aliases(config).get(".".join(path))
    if alias is not None:
        return _fields(config)[alias], (alias,)
    if len(path) > 1 and any(a.startswith(f"{path[0]}.") for a in _aliases(config)):
        raise _unknown(".".join(path), config, (), where)
    node = config
    full: list[str] = []
    for depth, name in enumerate(path):
        at = path[:depth]
        if not dataclasses.is_dataclass(node):
            raise ValueError(f"{where}: {'.'.join(at)} is a single setting, it has no key {_shown(name)}")
        group = _flat_group_of(node, name)
        if group is not None:
            node = getattr(node, group)
            full.append(group)
        types = _fields(node)
        if name not in types:
            raise _unknown(name, node, at, where)
        node = getattr(node, name)
        full.append(name)
        if depth == len(path) - 1 and dataclasses.is_dataclass(node):
            keys = ", ".join(_fields(node))
            raise ValueError(
                f"{where}: {'.'.join(path)} is a group of settings; set one of its keys ({keys})"
            )
    return types[path[-1]], tuple(full)


def _replace(
    node: T,
    tree: Mapping[str, Any],
    at: tuple[str, ...],
    where: str,
    leaves: dict,
    shown: tuple[str, ...] | None = None,
) -> T:
    """``node`` with ``tree``'s settings, nested groups first; records each leaf set (by its
    path ``at``; messages name the path as given, ``shown``)."""
    shown = at if shown is None else shown
    if not isinstance(tree, Mapping):
        group = ".".join(shown)
        raise ValueError(f"{where}: {group} is a group of settings, got {short(tree)}")
    tree = _unaliased(node, tree, where)
    tree, flat = _nested(node, tree, where)
    types = _fields(node)
    changes: dict[str, Any] = {}
    for name, value in tree.items():
        if name not in types:
            raise _unknown(str(name), node, shown, where)
        current = getattr(node, name)
        if dataclasses.is_dataclass(current):
            inner = shown if name in flat else (*shown, name)
            changes[name] = _replace(current, value, (*at, name), where, leaves, inner)
        else:
            changes[name] = _check_value(value, types[name], ".".join((*shown, name)), where)
            leaves[(*at, name)] = changes[name]
    if not changes:
        return node
    try:
        return dataclasses.replace(node, **changes)  # type: ignore[type-var]
    except (ValueError, TypeError, OverflowError) as exc:
        raise ValueError(f"{where}: {str(exc).strip()}") from None


def _check_kept(config: Any, leaves: Mapping[tuple[str, ...], Any], where: str) -> None:
    """Refuse a leaf that an enclosing config sets from its other fields (``task.decisions``
    follows ``steps``): the value would be dropped without a word."""
    for path, value in leaves.items():
        owner = config
        for name in path[:-1]:
            owner = getattr(owner, name)
        got = getattr(owner, path[-1])
        if got == value:
            continue
        try:  # the owner's own normal form (a layout's text) is kept, not dropped
            same = dataclasses.replace(owner, **{path[-1]: value}) == owner
        except (ValueError, TypeError):
            same = False
        if not same:
            raise ValueError(
                f"{where}: {'.'.join(path)} is set from other settings (it is {_shown(got)} here); "
                "change those instead"
            )


# ------------------------------------------------------------------------------- values
def _tuple_items(kind: Any) -> tuple[Any, int | None] | None:
    """(item type, fixed length or None) of a tuple type, else None."""
    if typing.get_origin(kind) is not tuple:
        return None
    args = typing.get_args(kind)
    if len(args) == 2 and args[1] is Ellipsis:
        return args[0], None
    if args and all(a == args[0] for a in args):
        return args[0], len(args)
    raise TypeError(f"unsupported tuple type {kind}")


def _shown(value: Any) -> str:
    """A bad value as echoed in a message: a string quoted, anything cut short."""
    return f"'{short(value)}'" if isinstance(value, str) else short(value)


def _describe(kind: Any) -> str:
    items = _tuple_items(kind)
    if items is None:
        return _KIND.get(kind, str(kind))
    item, length = items
    plural = {int: "integers", float: "numbers", bool: "true/false values", str: "strings"}[item]
    return f"{length} {plural}" if length else f"a list of {plural}"


def _check_value(value: Any, kind: Any, key: str, where: str) -> Any:
    """A file's (or parsed) value as its field's type: an int for a float is made a float."""
    items = _tuple_items(kind)
    if items is not None:
        item, length = items
        if isinstance(value, (list, tuple)) and (length is None or len(value) == length):
            try:
                return tuple(_check_value(v, item, key, where) for v in value)
            except ValueError:
                pass
        raise ValueError(f"{where}: {key} must be {_describe(kind)}, got {_shown(value)}")
    if kind not in _KIND:
        raise ValueError(f"{where}: {key} cannot be set from a file or --set")
    ok = isinstance(value, kind) and not (kind is not bool and isinstance(value, bool))
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        try:
            value, ok = float(value), True
        except OverflowError:  # a 400-digit TOML integer
            raise ValueError(f"{where}: {key} must be a finite number, got {_shown(value)}") from None
    if ok and kind is float and not math.isfinite(value):
        raise ValueError(f"{where}: {key} must be a finite number, got {_shown(value)}")
    if not ok:
        raise ValueError(f"{where}: {key} must be {_describe(kind)}, got {_shown(value)}")
    return value


def _parse_text(text: str, kind: Any, key: str, where: str) -> Any:
    """A ``--set`` value parsed as ``kind`` (ASCII decimal numbers only: no ``1_000``, ``0x10``)."""
    items = _tuple_items(kind)
    if items is not None:
        parts = [p.strip() for p in text.split(",")] if text else []
        if items[1] is not None and len(parts) != items[1]:
            raise ValueError(f"{where}: {key} must be {_describe(kind)}, got {_shown(text)}")
        try:
            return tuple(_parse_text(p, items[0], key, where) for p in parts)
        except ValueError:
            raise ValueError(f"{where}: {key} must be {_describe(kind)}, got {_shown(text)}") from None
    if kind is bool and text in ("true", "false"):
        return text == "true"
    if kind is int and _INT.fullmatch(text):
        return int(text)
    if kind is float and _FLOAT.fullmatch(text):
        return _check_value(float(text), float, key, where)
    if kind is str:
        return text
    raise ValueError(f"{where}: {key} must be {_describe(kind)}, got {_shown(text)}")
