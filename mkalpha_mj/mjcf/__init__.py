"""MJCF generation: the robot and arena builders, the planar model, the scene runtime and ``models/``."""
