"""What the study report covers (issue 7): the studies of the paper, their claims, and the settings
the paper leaves open, as :mod:`studies.report` renders them into ``logs/REPORT.md``.

:data:`STUDIES` lists each experiment (its folder under the logs, its title with the
paper's section, the paper's claim in its own terms, its figures and its command);
:data:`EVOLUTION_SETTINGS` and :data:`GA_SETTINGS` list the open settings (a label, where
the value is in a run's ``config.json``, and what the paper says of it).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Study:
    """One experiment of the paper and where its outputs live.

    Attributes:
        key: Its directory under the logs (and its script ``studies/<key>.py``).
        title: Section title, with the paper's section.
        claim: What the paper claims, in its own terms.
        figures: Globs, relative to the study directory, of the figures to embed.
        script: The command that produces it.
    """

    key: str
    title: str
    claim: str
    figures: tuple[str, ...] = ("*.png",)
    script: str = ""

    @property
    def command(self) -> str:
        """The command line that produces the study."""
        return self.script or f"python studies/{self.key}.py"


STUDIES: tuple[Study, ...] = (
    Study(
        "ga_sensor_layout",
        "Sensor-placement GA (paper §3, Table 1)",
        "A steady-state GA (Table 1: population 200, tournament 3, 1-point crossover, mutation 0.9, "
        "200,000 evaluations) with fitness (1) over 100 random desirability strings finds the layout "
        "`101000010000010`: 4 sensors at 0, 48, 168 and 312 degrees. Only the forward region's weight "
        "(0.7) is given.",
        ("default_weights/convergence.png", "default_weights/layouts_polar.png"),
    ),
    Study(
        "conclusive",
        "The conclusive runs: layouts and GP against NN at 10 seeds and 200 GE (issue 13)",
        "With the same GP, the GA-evolved sensor arrangement gives a better average fitness than 4 "
        "uniformly spaced sensors (§6), and GP a better control strategy than the evolved neural "
        "controller (§7, Fig. 3b), both over 1000 generation equivalents.",
        ("conclusive.png",),
    ),
    Study(
        "gp_layout_vs_uniform",
        "GP: the GA layout against a uniform layout (paper §6, experiment 1)",
        "With the same GP, the GA-evolved sensor arrangement gives a better average fitness after 600 "
        "decision steps than 4 uniformly spaced sensors, over 1000 generation equivalents.",
    ),
    Study(
        "gp_exploration",
        "GP exploration and collisions (paper §7, Fig. 3a)",
        "Exploration rises and collisions become more and more infrequent over the generations (each "
        "point the average of 10 runs); the best GP individual covers an area of 254 in 600 decision "
        "steps (the unit is not given).",
    ),
    Study(
        "gp_robustness",
        "GP robustness in arenas it never saw (paper §1, §8)",
        "The evolved controller shows robust performance even when the robot is placed in a completely "
        "different, dynamically changing environment, or when the obstacles are moved around.",
    ),
    Study(
        "gp_vs_nn",
        "GP against the hybrid neural network (paper §5, §7, Fig. 3b)",
        "GP generates a better control strategy than the evolved neural controller for an equal number "
        "of generations (average fitness over 1000 generation equivalents, and the generations needed "
        "to reach a given fitness).",
    ),
    Study(
        "offline_vs_online",
        "Offline GP against Nordin-Banzhaf on-line evolution (paper §7)",
        "Collisions per minute over 60 minutes in the complex arena: the on-line method evolves a "
        "comparably good strategy only 40 to 60 minutes after training starts, the offline GP "
        "converges much faster, and the converged on-line controller keeps only a small advantage.",
    ),
    Study(
        "fidelity",
        "The planar fidelity against the wheeled model (ours, issue 12; not a claim of the paper)",
        "(Not in the paper.) A planar rigid-body model of MKalpha, about 3x cheaper than the wheeled "
        "one, ranks controllers as the wheeled model does: fitness rank correlation >= 0.9 in the maze "
        "on the same episodes, with the wheeled retest on other episodes as the ceiling.",
        ("fidelity.png",),
    ),
    Study(
        "planar_walls",
        "Planar against wheeled at walls: why planar-evolved bests lose when re-scored (ours, issue 13)",
        "(Not in the paper.) The planar fidelity validated on random and committed controllers should also "
        "rank the controllers evolved in it as the wheeled model does; where it does not, the wall-slide "
        "primitive shows where the two models part.",
        ("walls.png",),
    ),
    Study(
        "codesign",
        "Sensor layout x controller: the ground truth of 1,365 layouts, and co-evolution (ours, issue 14)",
        "(Not in the paper, which designs in two stages: the GA picks the layout by formula (1), §3, then "
        "the GP evolves its controller, §4.) How good is that sequential choice against the best layout "
        "for the task, how well does formula (1) rank layouts, and does evolving layout and controller "
        "together do better at an equal budget?",
        ("ranked.png", "slots_polar.png", "screen_vs_refined.png"),
        "python studies/codesign_landscape.py --budget full --failures --robustness --motion "
        "--analog --sensor-counts 1,2,3,4,5,6",
    ),
)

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
