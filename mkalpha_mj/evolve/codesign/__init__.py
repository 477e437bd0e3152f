"""Layout and controller evolved together."""
