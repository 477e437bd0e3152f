"""What the study report covers (docs/decisions.md D14): the studies of the paper, their claims, and the
settings
the paper leaves open, as :mod:`studies.report` renders them into ``logs/REPORT.md``.

:data:`STUDIES` lists each experiment (its folder under the logs, its title with the
paper's section, the paper's claim in its own terms, its figures and its command);
:data:`EVOLUTION_SETTINGS` and :data:`GA_SETTINGS` list the open settings (a label, where
the value is in a run's ``config.json``, and what the paper says of it).
"""

from __future__ import annotations

from studies.registry import STUDIES, Study

__all__ = ["BENCH_CLAIM", "DEMO_CLAIM", "EVOLUTION_SETTINGS", "GA_SETTINGS", "STUDIES", "Study"]


BENCH_CLAIM = (
    "The paper gives no timings. The one size it implies is its GP budget: 1000 generation "
    "equivalents of 50 evaluations, each 10 episodes of 600 decisions."
)
DEMO_CLAIM = (
    "Not a claim of the paper: the whole pipeline (GA layout, GP run, arenas never seen, recording, "
    "C export and firmware, this report) at a small budget, as `make demo` runs it."
)

# (label, path in an evolution run's config.json["config"], what the paper says)
EVOLUTION_SETTINGS: tuple[tuple[str, str, str], ...] = (
    ("decision period (s)", "task.decision_period_s", "one decision per percept evaluation; no time given"),
    ("forward/backward step (m)", "task.step_m", "'step size' named, no value"),
    ("sensor error probability", "task.sensor_error_prob", "named, no value"),
    ("faulty trigger probability", "task.faulty_trigger_prob", "named, no value"),
    ("actuator error probability", "task.actuator_error_prob", "named, no value"),
    ("area cell side (m)", "task.cell_m", "area 254 in 600 steps, unit not given"),
    ("fitness per area cell", "task.area_weight", "weighted multi-objective, weights not given"),
    ("fitness lost per collision", "task.collision_penalty", "weighted multi-objective, weights not given"),
    (
        "maze rows / cols (cells)",
        "arena_config.maze_rows,arena_config.maze_cols",
        "'a large maze-like environment'",
    ),
    ("maze cell (m)", "arena_config.maze_cell_m", "not given"),
    (
        "fixed / moving obstacles",
        "arena_config.fixed_obstacles,arena_config.moving_obstacles",
        "'strategically placed obstacles', dynamic; no count",
    ),
    ("obstacle speed (m/s)", "arena_config.obstacle_speed_m_s", "not given"),
    ("loose objects (complex arena)", "arena_config.loose_objects", "loose objects, no count"),
    ("reseed after (evaluations without a new best)", "reseed_after", "'a long time'"),
    ("GP tournament (share of population)", "gp.tournament_fraction", "5% to 10%"),
    ("GP subtree mutation probability", "gp.subtree_mutation_prob", "'very low', proportional to depth"),
    ("GP mutation gain on low fitness", "gp.mutation_fitness_gain", "'inversely related to fitness'"),
    ("GP initial depth (min / max)", "gp.init_min_depth,gp.init_max_depth", "not given"),
    ("NN Gaussian mutation sigma", "nn.sigma", "'random mutation', no size"),
    ("NN arithmetic crossover share", "nn.arithmetic_share", "'arithmetic and/or uniform'"),
    ("physics time step (s)", "robot.timestep_s", "no simulator details"),
    ("robot mass (kg)", "robot.mass_kg", "not given"),
)
GA_SETTINGS: tuple[tuple[str, str, str], ...] = (
    ("region weights (forward first, CCW)", "region_weights", "only forward 0.7 (Fig. 2 not in the text)"),
    ("region 0 starts at (deg)", "region_start_deg", "regions of 45 degrees, placement not given"),
    ("1-point crossover probability", "crossover_prob", "0.8 to 1.0"),
    ("sensor_cost variant: points per sensor", "sensor_cost", "not in the paper (our variant)"),
    ("redundancy variant: points per close pair", "redundancy_penalty", "not in the paper (our variant)"),
    ("redundancy variant: close within (deg)", "redundancy_within_deg", "not in the paper (our variant)"),
)
