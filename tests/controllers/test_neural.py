"""The hybrid neural controller (paper §5, Table 3): forward pass, operators, evolution, files."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from mkalpha_mj.cli import main as cli
from mkalpha_mj.controllers import neural
from mkalpha_mj.controllers.files import load_controller
from mkalpha_mj.evolve.controllers.config import EvolutionConfig
from mkalpha_mj.evolve.controllers.run import read_history, run_evolution


def _hand_net() -> np.ndarray:
    """4 inputs, 2 hidden, 4 outputs: h0 = tanh(x0), h1 = tanh(x1 + 0.5);
    out = (3 h0, 0, 2 h1, 0.1 - h0)."""
    w1 = np.zeros((4, 2))
    w1[0, 0] = 1.0
    w1[1, 1] = 1.0
    b1 = np.array([0.0, 0.5])
    w2 = np.zeros((2, 4))
    w2[0, 0] = 3.0
    w2[1, 2] = 2.0
    w2[0, 3] = -1.0
    b2 = np.array([0.0, 0.0, 0.0, 0.1])
    return np.concatenate([w1.ravel(), b1, w2.ravel(), b2])


def test_forward_pass_of_a_hand_set_network() -> None:
    """The outputs are tanh(x W1 + b1) W2 + b2 with the documented genome order, the
    command is the argmax, and the table lists the command of every percept number."""
    w = _hand_net()
    assert w.size == neural.n_weights(4, 2) == 22
    x = np.array([[1, 0, 0, 0], [0, 0, 0, 0], [0, 1, 0, 0], [1, 1, 1, 1]], dtype=float)
    out = neural.forward(w, x, hidden=2)
    t1, th, t15 = math.tanh(1.0), math.tanh(0.5), math.tanh(1.5)
    expected = [
        [3 * t1, 0.0, 2 * th, 0.1 - t1],
        [0.0, 0.0, 2 * th, 0.1],
        [0.0, 0.0, 2 * t15, 0.1],
        [3 * t1, 0.0, 2 * t15, 0.1 - t1],
    ]
    np.testing.assert_allclose(out, expected, rtol=0, atol=1e-15)
    assert list(neural.commands(w, x, hidden=2)) == [0, 2, 2, 0]
    # percept p feeds bit k as input k: bit 0 set -> 3 tanh(1) = 2.28 beats 2 tanh(1.5) = 1.81
    assert neural.table(w, 4, hidden=2) == tuple(0 if p & 1 else 2 for p in range(16))


def test_argmax_ties_go_to_the_lowest_command_and_biases_pick_a_command() -> None:
    """All-zero weights tie every output, so every percept maps to command 0; an output
    bias alone makes its command the whole table."""
    zero = np.zeros(neural.n_weights(4))
    assert neural.table(zero, 4) == (0,) * 16
    for c in range(4):
        w = zero.copy()
        w[-4 + c] = 1.0
        assert neural.table(w, 4) == (c,) * 16


def test_paper_network_has_184_weights_and_rejects_other_counts() -> None:
    """4 inputs, 20 hidden, 4 outputs is 4*20 + 20 + 20*4 + 4 = 184 weights; any other
    count or a non-finite weight is one ValueError naming the counts."""
    assert neural.n_weights(4) == 184
    with pytest.raises(ValueError, match=r"needs 184 weights .* got 183"):
        neural.validate_weights(np.zeros(183), 4)
    with pytest.raises(ValueError, match="finite"):
        neural.validate_weights([math.nan] * 184, 4)


@pytest.mark.parametrize("seed", range(5))
def test_operators_keep_the_length_and_leave_their_inputs_unchanged(seed: int) -> None:
    """Every operator (and breed) returns a new array of the parents' length; the parents
    are bit-for-bit what they were; each does what its name says."""
    rng = np.random.default_rng(seed)
    cfg = neural.NNConfig()
    a = neural.random_weights(rng, 4, cfg)
    b = neural.random_weights(rng, 4, cfg)
    a0, b0 = a.copy(), b.copy()
    ops = {
        "arithmetic": neural.arithmetic_crossover(a, b, rng),
        "uniform": neural.uniform_crossover(a, b, rng),
        "swap": neural.swap_mutation(a, rng),
        "gaussian": neural.gaussian_mutation(a, rng, cfg.sigma, cfg.per_weight),
        "breed": neural.breed([a, b], rng, cfg),
    }
    for name, child in ops.items():
        assert child.shape == a.shape, name
        assert child is not a and child is not b, name
    assert np.array_equal(a, a0) and np.array_equal(b, b0)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    arith = ops["arithmetic"]
    assert np.all((arith >= lo - 1e-12) & (arith <= hi + 1e-12))
    assert np.all((ops["uniform"] == a) | (ops["uniform"] == b))
    swapped = ops["swap"] != a
    assert swapped.sum() == 2 and sorted(ops["swap"]) == sorted(a)
    assert (ops["gaussian"] != a).sum() >= 1


def test_nn_config_rejects_impossible_settings() -> None:
    """Probabilities outside [0, 1], a tournament larger than the population and
    non-positive spreads are one ValueError each."""
    with pytest.raises(ValueError, match="probability"):
        neural.NNConfig(crossover_prob=1.5)
    with pytest.raises(ValueError, match="tournament_size"):
        neural.NNConfig(population=4, tournament_size=5)
    with pytest.raises(ValueError, match="sigma"):
        neural.NNConfig(sigma=0.0)


def test_evolve_nn_writes_an_nn_controller_with_its_weights(tmp_path: Path) -> None:
    """`mkalpha evolve nn` (smoke budget, real MuJoCo episodes through the shared loop)
    saves its best as kind nn with 184 weights whose compiled table is the stored one,
    and the same seed gives the same history."""
    out = tmp_path / "nn"
    args = ["-q", "evolve", "nn", "--budget", "smoke", "--seed", "3", "--out", str(out)]
    assert cli([*args, "--backend", "serial"]) == 0
    data = json.loads((out / "best_controller.json").read_text())
    assert data["kind"] == "nn" and len(data["weights"]) == 184 and data["hidden"] == 20
    ctl = load_controller(out / "best_controller.json")
    assert ctl.table == neural.table(data["weights"], 4)
    again = run_evolution(EvolutionConfig.preset("nn", "smoke"), 3, tmp_path / "again", backend="serial")
    assert read_history(out / "history.csv") == read_history(tmp_path / "again" / "history.csv")
    assert again.controller.weights == ctl.weights


def test_an_nn_file_with_the_wrong_weight_count_is_one_line_of_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A controller file of kind nn with 10 weights is refused by `mkalpha evaluate`
    with exit status 2 and a single stderr line naming the expected count."""
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"kind": "nn", "layout": "101000010000010", "weights": [0.1] * 10}))
    assert cli(["evaluate", str(bad), "--runs", "1", "--steps", "5", "--backend", "serial"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "needs 184 weights" in err[0] and "got 10" in err[0]
