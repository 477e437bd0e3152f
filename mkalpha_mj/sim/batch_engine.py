"""The ``batch`` backend: many episodes stepped together by ``mujoco.batch`` (paper §4, docs/decisions.md D5).

:class:`mkalpha_mj.sim.simulator.Simulator` runs one episode at a time in a
Python loop; here every (table, seed) job of a call runs as one simulation of
a persistent :class:`mujoco.batch.Batch`, all in lockstep, one decision at a
time: MuJoCo steps them in C threads with the GIL released, and percepts,
table lookups, wheel or chassis targets, collisions and coverage are numpy
operations over all simulations at once.

The results are byte-identical to the serial engine's (``tests/evaluate/test_rollout.py``):

* each episode starts from the state the serial engine reaches (the same
  :func:`mkalpha_mj.mjcf.scene_runtime.apply_placement` on a scratch ``MjData``, the same extra
  ``mj_forward``), copied into its simulation as MuJoCo's full integration state;
* a decision is ``nsub - 1`` steps with sensors disabled and one with them, as
  :func:`mkalpha_mj.mjcf.scene_runtime.step_decision` (under decision jitter, the
  simulations of each decision's length are stepped together);
* every value that feeds the physics is computed with the same floating-point
  operations (elementwise ``+``, ``*``, comparisons are exact in numpy; the
  planar fidelity's ``cos``/``sin`` use :mod:`math`, as the serial loop does);
* an episode whose physics fails in the batch (a MuJoCo warning, a non-finite
  state) is re-run by the serial engine, which scores it exactly as it would.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import mujoco.batch
import numpy as np

from mkalpha_mj.mjcf.planar import planar_increments
from mkalpha_mj.mjcf.scene_runtime import apply_placement
from mkalpha_mj.sim.episode import EpisodeResult, blocked_move, wheel_increments
from mkalpha_mj.sim.simulator import Simulator

__all__ = ["BatchRunner"]

_SENSOR_OFF = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
_STATE = mujoco.mjtState.mjSTATE_INTEGRATION


class BatchRunner:
    """Runs (table, seed) jobs of one scene as simulations of persistent batches.

    Args:
        sim: The scene's serial engine: its model, index and episode draws are
            used, and it re-runs any episode whose physics fails in the batch.
        nthread: MuJoCo threads.
        max_sims: Most simulations in one batch (larger calls run in rounds).
    """

    def __init__(self, sim: Simulator, nthread: int = 1, max_sims: int = 256) -> None:
        if nthread < 1 or max_sims < 1:
            raise ValueError(f"nthread and max_sims must be >= 1, got {nthread}, {max_sims}")
        self.sim = sim
        self.nthread = nthread
        self.max_sims = max_sims
        self._batch: mujoco.batch.Batch | None = None
        self.episodes_rerun = 0

    def _ensure(self, n: int) -> mujoco.batch.Batch:
        if self._batch is None or self._batch.nsim < n:
            self._batch = mujoco.batch.Batch(self.sim.model, n, nthread=self.nthread, persistent=True)
        return self._batch

    def run(self, jobs: Sequence[tuple[tuple[int, ...], int]]) -> list[EpisodeResult]:
        """The results of ``jobs`` in order, identical to ``Simulator.result`` on each."""
        out: list[EpisodeResult] = []
        size = min(self.max_sims, max(1, len(jobs)))
        for start in range(0, len(jobs), size):
            out.extend(self._round(jobs[start : start + size]))
        return out

    # ------------------------------------------------------------------ one round
    def _round(self, jobs: Sequence[tuple[tuple[int, ...], int]]) -> list[EpisodeResult]:
        sim = self.sim
        scene, index, m = sim.scene, sim.index, sim.model
        task, robot = scene.task, scene.robot
        n = len(jobs)
        batch = self._ensure(n)
        ids = np.arange(n)
        n_sensors = sim.layout.n_sensors
        decisions = task.decisions

        # Start states: the serial engine's placement, copied in whole, and its first sensors.
        batch.reset(ids=ids, stage=int(mujoco.mjtStage.mjSTAGE_NONE))  # also clears the warnings
        draws = [sim.draws(seed) for _table, seed in jobs]
        scratch = mujoco.MjData(m)
        state = np.empty(batch.nstate)
        sd = np.empty((n, m.nsensordata))
        for i, dr in enumerate(draws):
            apply_placement(m, scratch, index, sim.arena, dr.placement)
            mujoco.mj_forward(m, scratch)  # as the serial engine (dm-control's reset ends so)
            mujoco.mj_getState(m, scratch, state, _STATE)
            batch.state[i] = state
            sd[i] = scratch.sensordata
        qpos = batch.bind("qpos")
        ctrl = batch.bind("ctrl")
        sensordata = batch.bind("sensordata")
        mocap_pos = batch.bind("mocap_pos")
        base_flags = int(m.opt.disableflags)

        lut = np.array([table for table, _seed in jobs], dtype=np.int64)
        flip = np.stack([dr.flip_mask for dr in draws])
        spur = np.stack([dr.spurious_mask for dr in draws])
        override = np.stack([dr.override for dr in draws])
        turn = np.stack([dr.turn_deg for dr in draws])
        movers = draws[0].movers
        mocap_rows = [index.obstacle_mocap[i] for i in movers]
        mover_xy = np.stack([dr.mover_xy for dr in draws]) if movers else None

        radr = list(index.range_adr)
        cadr = index.contact_adr
        qa = index.qpos_adr
        lo = task.min_range_m
        hi = np.array(robot.thresholds(n_sensors))
        # Jitter is a scene setting: every job of the batch has a plan, or none has.
        plans = [pl for _table, seed in jobs if (pl := sim.substep_plan(seed)) is not None]
        plan = np.stack(plans) if plans else None
        weights = (1 << np.arange(n_sensors)).astype(np.int64)
        planar = scene.planar_config
        step, per_deg = wheel_increments(task, robot)
        if planar is not None:
            step, per_deg = planar_increments(planar, task.step_m)
            ax, ay, ath = index.planar_actuators
        else:
            wl, wr = index.wheel_qpos_adr
            al, ar = index.wheel_actuators

        first_t = np.full((n, 1 << n_sensors), -1, dtype=np.int64)
        critical = np.zeros(n, dtype=np.int64)
        in_contact = np.zeros(n, dtype=bool)
        collisions = np.zeros(n, dtype=np.int64)
        contact_count = np.zeros(n, dtype=np.int64)
        blocked_count = np.zeros(n, dtype=np.int64)
        executed = np.empty((n, decisions), dtype=np.int64)
        cells = np.empty((n, decisions, 2), dtype=np.int64)
        onset_rule = task.collision_rule == "onset"
        limit = task.blocked_progress * task.step_m
        pose_width = 3 if planar is not None else 7  # x, y, yaw or the free joint's x..qz
        failed = np.zeros(n, dtype=bool)
        live = ids

        def percepts(sd: np.ndarray, t: int) -> np.ndarray:
            r = sd[:, radr]
            true = ((lo <= r) & (r < hi)).astype(np.int64) @ weights
            return np.asarray((true ^ flip[:, t]) | spur[:, t])

        p = percepts(sd, 0)
        rows = np.arange(n)
        for t in range(decisions):
            fresh = first_t[rows, p] < 0
            first_t[rows[fresh], p[fresh]] = t
            critical += p != 0
            command = lut[rows, p]
            ov = override[:, t]
            command = np.where(ov >= 0, ov, command)
            executed[:, t] = command
            start = qpos[:n, qa : qa + pose_width].copy()
            if planar is not None:
                q = qpos[:n, qa : qa + 3]
                w = turn[:, t] * per_deg
                tx, ty, tth = q[:, 0].copy(), q[:, 1].copy(), q[:, 2].copy()
                for i in np.flatnonzero((command == 0) | (command == 3)).tolist():
                    s = step if command[i] == 0 else -step
                    yaw = float(q[i, 2])
                    tx[i] = float(q[i, 0]) + s * math.cos(yaw)
                    ty[i] = float(q[i, 1]) + s * math.sin(yaw)
                right, left = command == 1, command == 2
                tth[right] = q[right, 2] - w[right]
                tth[left] = q[left, 2] + w[left]
                ctrl[:n, ax], ctrl[:n, ay], ctrl[:n, ath] = tx, ty, tth
            else:
                w = turn[:, t] * per_deg
                straight = np.where(command == 0, step, -step)
                turning = (command == 1) | (command == 2)
                left = np.where(turning, np.where(command == 1, w, -w), straight)
                right = np.where(turning, np.where(command == 1, -w, w), straight)
                ctrl[:n, al] = qpos[:n, wl] + left
                ctrl[:n, ar] = qpos[:n, wr] + right
            if mover_xy is not None:
                for j, row in enumerate(mocap_rows):
                    mocap_pos[:n, row, :2] = mover_xy[:, t, j]
            if plan is None:
                live = self._step_decision(batch, live, base_flags, sim.n_sub, failed)
            else:  # decision jitter: the live simulations stepped in groups of equal length
                steps_now = plan[live, t]
                kept = [
                    self._step_decision(batch, live[steps_now == k], base_flags, int(k), failed)
                    for k in np.unique(steps_now).tolist()
                ]
                live = np.sort(np.concatenate(kept)) if kept else live
            sd = sensordata[:n]
            found, dist = sd[:, cadr], sd[:, cadr + 1]
            onset = ~in_contact & (found > 0) & (dist <= 0)
            release = in_contact & (found <= 0)
            in_contact = (in_contact | onset) & ~release
            contact_count += in_contact
            blocked = np.zeros(n, dtype=bool)
            end = qpos[:n, qa : qa + pose_width]
            for i in np.flatnonzero(in_contact & ((command == 0) | (command == 3))).tolist():
                c = int(command[i])
                blocked[i] = blocked_move(
                    c, True, start[i].tolist(), end[i].tolist(), 0, planar is not None, limit
                )
            blocked_count += blocked
            collisions += onset if onset_rule else blocked
            q = qpos[:n]
            cells[:, t, 0] = np.floor(q[:, qa] / task.cell_m)
            cells[:, t, 1] = np.floor(q[:, qa + 1] / task.cell_m)
            p = percepts(sd, t + 1)

        warned = batch.warning[:n, :, 1].sum(axis=1) > 0  # mjWarningStat (lastinfo, number)
        finite = np.isfinite(qpos[:n]).all(axis=1) & np.isfinite(batch.bind("qvel")[:n]).all(axis=1)
        failed |= warned | ~finite
        results: list[EpisodeResult] = []
        for i, (table, seed) in enumerate(jobs):
            if failed[i]:
                self.episodes_rerun += 1
                results.append(sim.result(table, seed))
                continue
            order = np.flatnonzero(first_t[i] >= 0)
            consulted = tuple(int(x) for x in order[np.argsort(first_t[i, order])])
            n_cells = len({(int(a), int(b)) for a, b in cells[i].tolist()})
            fwd = executed[i] == 0
            forward_cells = len({(int(a), int(b)) for a, b in cells[i][fwd].tolist()})
            behaviour = (
                int(contact_count[i]),
                int(blocked_count[i]),
                int(fwd.sum()),
                int((executed[i] == 3).sum()),
                forward_cells,
            )
            count = int(collisions[i])
            fitness = task.area_weight * n_cells - task.collision_penalty * count
            results.append(
                EpisodeResult(
                    seed=int(seed),
                    area_cells=n_cells,
                    area_m2=n_cells * task.cell_m**2,
                    collisions=count,
                    critical_decisions=int(critical[i]),
                    encountered_cases=len(consulted),
                    decisions=decisions,
                    fitness=fitness,
                    failed=False,
                    consulted=consulted,
                    behaviour=behaviour,
                )
            )
        return results

    @staticmethod
    def _step_decision(
        batch: mujoco.batch.Batch, live: np.ndarray, base_flags: int, nsub: int, failed: np.ndarray
    ) -> np.ndarray:
        """One decision of the live simulations (sensors on the last substep only); drop failures.

        The batch steps on its model (``batch.model``), so the sensor flag is set there,
        as :func:`mkalpha_mj.mjcf.scene_runtime.step_decision` sets it on the serial engine's model (a
        per-simulation ``expand("opt.disableflags")`` gives the same results at twice
        the cost of a step).
        """
        opt = batch.model.opt
        try:
            for nstep, flag in ((nsub - 1, base_flags | _SENSOR_OFF), (1, base_flags)):
                if nstep == 0 or not len(live):
                    continue
                opt.disableflags = flag
                try:
                    batch.step(ids=live, nstep=nstep)
                except mujoco.batch.SimulationError:
                    status = batch.status[live]
                    failed[live[status != 0]] = True
                    live = live[status == 0]
        finally:
            opt.disableflags = base_flags
        return live
