"""The region weights that would make a given genome optimal (paper §3, the paper's own layout).

The paper gives one desirability weight (forward, 0.7) and a best layout,
``101000010000010``. :func:`weights_making_optimal` asks which weights, nearest
to the configured ones, make a genome optimal in expectation under a variant
of fitness (1) (:mod:`mkalpha_mj.evolve.sensors.fitness`): a linear programme
over :func:`expected_fitness_affine`, whose answer is checked by enumerating
every genome (:func:`~mkalpha_mj.evolve.sensors.fitness.exact_optimum`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from mkalpha_mj.evolve.sensors.fitness import (
    N_REGIONS,
    FitnessModel,
    enumerate_genomes,
    exact_optimum,
    genome_array,
)

__all__ = ["WeightsForGenome", "expected_fitness_affine", "weights_making_optimal"]


def expected_fitness_affine(model: FitnessModel, genomes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The expected fitness of each genome as ``A @ w + b`` in the region weights ``w``.

    A desirability bit of region ``r`` is 1 with probability ``w[r]``, so the
    expected rate is ``w``; every variant's fitness is then affine in ``w`` for
    a fixed genome (its sensor count and neighbour pairs do not depend on ``w``).
    ``model.rates`` is not used. Infeasible genomes get rows of NaN.

    Returns:
        ``A`` of shape ``(m, 8)`` and ``b`` of shape ``(m,)``.
    """
    g = np.asarray(genomes, dtype=float)
    hit, false_alarm, missed, quiet = model.points
    coef = np.where(g > 0, hit - false_alarm, missed - quiet)  # d points / d q, per slot
    const = np.where(g > 0, false_alarm, quiet)
    onehot = np.eye(N_REGIONS)[model.regions]  # (S, 8)
    a = coef @ onehot
    b = const.sum(axis=1)
    k = g.sum(axis=1)
    if model.variant == "sensor_cost":
        b = b - model.sensor_cost * k
    else:
        if model.variant == "redundancy":
            b = b - model.redundancy_penalty * ((g @ model.neighbours) * g).sum(axis=1)
        safe = np.maximum(k, 1.0)
        a, b = a / safe[:, None], b / safe
    feasible = (k >= model.min_sensors) & (k <= model.max_sensors)
    a[~feasible] = np.nan
    b[~feasible] = np.nan
    return a, b


@dataclass(frozen=True)
class WeightsForGenome:
    """The region weights nearest to a starting set that make a genome optimal.

    Attributes:
        genome: The genome wanted optimal.
        variant: The fitness variant.
        weights: The nearest weights found (L1 distance), or ``None`` if none exist.
        changed: Regions whose weight changed, as ``{region: (old, new)}``.
        l1_change: Sum of absolute weight changes.
        verified: Whether enumerating every genome under the expected fitness with
            these (rounded) weights confirms the genome is optimal (ties allowed).
        n_tied: How many genomes share the optimum then (same-region slots tie).
        reason: Why no weights exist, when ``weights`` is ``None``.
    """

    genome: str
    variant: str
    weights: tuple[float, ...] | None
    changed: Mapping[int, tuple[float, float]]
    l1_change: float | None
    verified: bool
    n_tied: int
    reason: str = ""


def weights_making_optimal(
    model: FitnessModel,
    genome: str,
    start: Sequence[float],
    pinned: Mapping[int, float] | None = None,
    digits: int = 4,
) -> WeightsForGenome:
    """The weights closest to ``start`` under which ``genome`` is optimal in expectation.

    Solves a linear programme: minimise ``sum |w - start|`` subject to the
    genome's expected fitness being at least that of every other feasible
    genome (all 1,940 for the paper's robot), ``0 <= w <= 1`` and the
    ``pinned`` weights held (by default the forward 0.7, the only weight the
    paper gives). Genomes that tie with ``genome`` for every ``w`` (slots in
    the same regions) are no obstacle and are skipped. The answer is rounded to
    ``digits`` decimals and checked by enumeration.

    Args:
        model: Variant and its settings (its rates are not used).
        genome: The genome wanted optimal, e.g. ``"101000010000010"``.
        start: The weights to stay close to (the configured ones).
        pinned: ``{region: weight}`` held fixed; default ``{0: start[0]}``.
        digits: Decimals of the reported weights.

    Returns:
        A :class:`WeightsForGenome`.
    """
    start_w = np.asarray(start, dtype=float)
    pins = {0: float(start_w[0])} if pinned is None else dict(pinned)
    target = genome_array(genome)
    if target.shape[1] != model.n_slots:
        raise ValueError(f"genome {genome!r} has {target.shape[1]} genes, expected {model.n_slots}")
    t_a, t_b = expected_fitness_affine(model, target)
    if np.isnan(t_b[0]):
        return WeightsForGenome(
            genome,
            model.variant,
            None,
            {},
            None,
            False,
            0,
            reason=f"{genome} is not a feasible genome of this variant",
        )
    others = enumerate_genomes(model.n_slots, model.max_sensors)
    a, b = expected_fitness_affine(model, others)
    ok = ~np.isnan(b)
    a, b = a[ok], b[ok]
    da, db = a - t_a[0], b - t_b[0]
    structural_tie = (np.abs(da).max(axis=1) < 1e-12) & (np.abs(db) < 1e-12)
    da, db = da[~structural_tie], db[~structural_tie]
    if np.any((np.abs(da).max(axis=1) < 1e-12) & (db > 1e-12)):
        return WeightsForGenome(
            genome,
            model.variant,
            None,
            {},
            None,
            False,
            0,
            reason="another genome in the same regions always beats it (no weights help)",
        )
    margin = 0.5 * 10.0 ** (-digits)  # strict wins survive rounding to `digits` decimals
    x = _nearest_weights(da, db, start_w, pins, margin)
    if x is None:  # the genome may still tie with the best, without the margin
        x = _nearest_weights(da, db, start_w, pins, 0.0)
    if x is None:
        held = ", ".join(f"region {r} = {v:g}" for r, v in sorted(pins.items()))
        return WeightsForGenome(
            genome,
            model.variant,
            None,
            {},
            None,
            False,
            0,
            reason=f"no weights in [0, 1] with {held} make it optimal",
        )
    return _verified(model, genome, start_w, np.round(x, digits))


def _nearest_weights(
    da: np.ndarray,
    db: np.ndarray,
    start_w: np.ndarray,
    pins: Mapping[int, float],
    margin: float,
) -> np.ndarray | None:
    """Solve ``min sum |w - start|`` s.t. ``da @ w <= -db - margin``, ``0 <= w <= 1``, pins."""
    from scipy.optimize import linprog  # scipy comes with dm-control

    n = N_REGIONS
    eye = np.eye(n)
    # variables: w (n), then d (n) with d >= |w - start|
    a_ub = np.vstack(
        [np.hstack([da, np.zeros((da.shape[0], n))]), np.hstack([eye, -eye]), np.hstack([-eye, -eye])]
    )
    b_ub = np.concatenate([-db - margin, start_w, -start_w])
    bounds: list[tuple[float, float | None]] = [
        (pins[r], pins[r]) if r in pins else (0.0, 1.0) for r in range(n)
    ]
    bounds += [(0.0, None)] * n
    res = linprog(
        np.concatenate([np.zeros(n), np.ones(n)]), A_ub=a_ub, b_ub=b_ub, bounds=bounds, method="highs"
    )
    return np.asarray(res.x[:n]) if res.status == 0 else None


def _verified(model: FitnessModel, genome: str, start_w: np.ndarray, w: np.ndarray) -> WeightsForGenome:
    expected = FitnessModel.from_rates(
        model.variant,
        w,
        model.regions,
        model.max_sensors,
        points=model.points,
        sensor_cost=model.sensor_cost,
        redundancy_penalty=model.redundancy_penalty,
        redundancy_within_deg=model.redundancy_within_deg,
    )
    best = exact_optimum(expected)
    changed = {
        r: (float(start_w[r]), float(w[r])) for r in range(N_REGIONS) if abs(w[r] - start_w[r]) > 1e-12
    }
    return WeightsForGenome(
        genome=genome,
        variant=model.variant,
        weights=tuple(float(x) for x in w),
        changed=changed,
        l1_change=float(np.abs(w - start_w).sum()),
        verified=genome in best,
        n_tied=len(best.genomes),
    )
