"""The hybrid neural controller: a network whose weights a GA evolves (paper §5, Table 3).

"The neural controller is represented as an array of real valued weights ...
designed to accept sensor inputs and generate motor control commands" (§5),
with 20 hidden neurons (Table 3). Here:

* **inputs**: the N percept bits as 0/1 (layout order), N = 4;
* **hidden layer**: 20 neurons, ``tanh`` activation (smooth, symmetric, bounded:
  the usual choice for small evolved controllers; Table 3 does not say);
* **outputs**: 4 linear units, one per command; the command is the argmax,
  ties going to the lowest command number;
* **genome**: one flat float64 array ``[W1 (N x 20), b1 (20), W2 (20 x 4), b2 (4)]``,
  184 weights for N = 4, row-major.

Variation (§5: "arithmetic and/or uniform crossover and swap and/or random
mutation"), pure functions of a :class:`numpy.random.Generator`, never
changing their inputs and always keeping the length:

* :func:`arithmetic_crossover`: ``l * a + (1 - l) * b`` with ``l ~ U(0, 1)``;
* :func:`uniform_crossover`: each weight from either parent with p = 1/2;
* :func:`swap_mutation`: two weights exchange places;
* :func:`gaussian_mutation`: each weight gets ``N(0, sigma)`` noise with
  probability ``per_weight``.

With digital percepts the network is a function of 2**N inputs only, so it
compiles to a 2**N-entry table (:func:`table`) for the fast engine and the
robot.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from mkalpha_mj.world.checks import check_counts, check_positive, check_probabilities

__all__ = [
    "NNConfig",
    "arithmetic_crossover",
    "breed",
    "commands",
    "forward",
    "gaussian_mutation",
    "n_weights",
    "random_weights",
    "swap_mutation",
    "table",
    "uniform_crossover",
    "validate_weights",
]

N_COMMANDS = 4
MAX_HIDDEN = 1024
MAX_POPULATION = 100_000
"""Largest population of a network search (as the GA's ``--population``)."""
"""Most hidden neurons a controller file may give."""


@dataclass(frozen=True)
class NNConfig:
    """Settings of the hybrid neural controller and its GA (Table 3 where it speaks).

    Attributes:
        hidden: Hidden neurons (20, Table 3).
        init_std: Standard deviation of the initial weights (assumed 1.0).
        crossover_prob: Probability of crossover per child (0.95, Table 3).
        arithmetic_share: Share of crossovers that are arithmetic (the rest uniform).
        mutation_prob: Probability of mutating a child (0.05, Table 3).
        swap_share: Share of mutations that are swaps (the rest Gaussian).
        sigma: Standard deviation of Gaussian mutation (assumed 0.3).
        per_weight: Probability that Gaussian mutation touches a weight (assumed 0.1).
        population: Population size (50, Table 3).
        tournament_size: Tournament size (5 = 10% of 50, Table 3: 5-10%).
    """

    hidden: int = 20
    init_std: float = 1.0
    crossover_prob: float = 0.95
    arithmetic_share: float = 0.5
    mutation_prob: float = 0.05
    swap_share: float = 0.5
    sigma: float = 0.3
    per_weight: float = 0.1
    population: int = 50
    tournament_size: int = 5

    def __post_init__(self) -> None:
        check_counts(self, 1, "hidden", high=MAX_HIDDEN)  # what a controller file accepts
        check_probabilities(
            self, "crossover_prob", "arithmetic_share", "mutation_prob", "swap_share", "per_weight"
        )
        check_positive(self, "init_std", "sigma")
        check_counts(self, 2, "population", high=MAX_POPULATION)
        if not 1 <= self.tournament_size <= self.population:
            raise ValueError(
                f"tournament_size {self.tournament_size} must be in 1..population={self.population}"
            )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready settings."""
        return asdict(self)


def n_weights(n_sensors: int, hidden: int = 20) -> int:
    """Genome length of a network with ``n_sensors`` inputs."""
    return n_sensors * hidden + hidden + hidden * N_COMMANDS + N_COMMANDS


def validate_weights(weights: Any, n_sensors: int, hidden: int = 20) -> np.ndarray:
    """The weights as a float64 array, checked for length and finiteness.

    Raises:
        ValueError: Naming the expected and the given weight count, or a
            non-finite weight.
    """
    if isinstance(weights, (str, bytes, dict)) or (
        isinstance(weights, (list, tuple))
        and any(isinstance(x, (bool, str, list, tuple, dict)) or x is None for x in weights)
    ):
        raise ValueError("nn weights must be a flat list of numbers")
    try:
        w = np.asarray(weights, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        raise ValueError("nn weights must be a flat list of finite numbers") from None
    expected = n_weights(n_sensors, hidden)
    if w.ndim != 1:
        raise ValueError("nn weights must be a flat list of numbers")
    if w.shape[0] != expected:
        raise ValueError(
            f"nn controller needs {expected} weights for {n_sensors} sensors and {hidden} hidden "
            f"neurons, got {w.size}"
        )
    if not np.all(np.isfinite(w)):
        raise ValueError("nn weights must be finite numbers")
    return w


def _unpack(w: np.ndarray, n: int, h: int) -> tuple[np.ndarray, ...]:
    i = 0
    w1 = w[i : i + n * h].reshape(n, h)
    i += n * h
    b1 = w[i : i + h]
    i += h
    w2 = w[i : i + h * N_COMMANDS].reshape(h, N_COMMANDS)
    i += h * N_COMMANDS
    b2 = w[i : i + N_COMMANDS]
    return w1, b1, w2, b2


def forward(weights: Sequence[float] | np.ndarray, inputs: np.ndarray, hidden: int = 20) -> np.ndarray:
    """Output activations for a batch of inputs, shape (batch, 4).

    Args:
        weights: The genome.
        inputs: (batch, N) or (N,) percept bits as 0/1.
        hidden: Hidden neurons.
    """
    x = np.atleast_2d(np.asarray(inputs, dtype=np.float64))
    w = validate_weights(weights, x.shape[1], hidden)
    w1, b1, w2, b2 = _unpack(w, x.shape[1], hidden)
    return np.asarray(np.tanh(x @ w1 + b1) @ w2 + b2)


def commands(weights: Sequence[float] | np.ndarray, inputs: np.ndarray, hidden: int = 20) -> np.ndarray:
    """The argmax command of each input row (ties to the lowest command)."""
    return np.argmax(forward(weights, inputs, hidden), axis=1)


def table(weights: Sequence[float] | np.ndarray, n_sensors: int, hidden: int = 20) -> tuple[int, ...]:
    """The 2**N-entry table: the command for each percept number (bit k = sensor k)."""
    p = np.arange(1 << n_sensors)
    bits = ((p[:, None] >> np.arange(n_sensors)[None, :]) & 1).astype(np.float64)
    return tuple(int(c) for c in commands(weights, bits, hidden))


def random_weights(rng: np.random.Generator, n_sensors: int, config: NNConfig) -> np.ndarray:
    """A random genome, ``N(0, init_std)`` per weight."""
    return rng.normal(0.0, config.init_std, size=n_weights(n_sensors, config.hidden))


def arithmetic_crossover(a: np.ndarray, b: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """``l * a + (1 - l) * b`` with one ``l ~ U(0, 1)``."""
    lam = float(rng.random())
    return np.asarray(lam * a + (1.0 - lam) * b)


def uniform_crossover(a: np.ndarray, b: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Each weight from ``a`` or ``b`` with probability 1/2."""
    mask = rng.random(a.shape[0]) < 0.5
    return np.where(mask, a, b)


def swap_mutation(w: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Exchange two distinct weights."""
    out = w.copy()
    i, j = rng.choice(w.shape[0], size=2, replace=False)
    out[i], out[j] = w[j], w[i]
    return out


def gaussian_mutation(w: np.ndarray, rng: np.random.Generator, sigma: float, per_weight: float) -> np.ndarray:
    """Add ``N(0, sigma)`` to each weight with probability ``per_weight`` (at least one)."""
    mask: np.ndarray = np.asarray(rng.random(w.shape[0]) < per_weight)
    if not mask.any():
        mask[int(rng.integers(0, w.shape[0]))] = True
    return np.asarray(w + np.where(mask, rng.normal(0.0, sigma, size=w.shape[0]), 0.0))


def breed(parents: Sequence[np.ndarray], rng: np.random.Generator, config: NNConfig) -> np.ndarray:
    """One child: crossover with ``crossover_prob`` (arithmetic or uniform), then
    mutation with ``mutation_prob`` (swap or Gaussian); the parents are untouched."""
    a = parents[0]
    b = parents[1] if len(parents) > 1 else parents[0]
    if a.shape != b.shape:
        raise ValueError(f"parents differ in length: {a.shape[0]} and {b.shape[0]}")
    child = a.copy()
    if rng.random() < config.crossover_prob:
        if rng.random() < config.arithmetic_share:
            child = arithmetic_crossover(a, b, rng)
        else:
            child = uniform_crossover(a, b, rng)
    if rng.random() < config.mutation_prob:
        if rng.random() < config.swap_share:
            child = swap_mutation(child, rng)
        else:
            child = gaussian_mutation(child, rng, config.sigma, config.per_weight)
    return child
