"""The robot's world as configuration: settings, checks, sensor layouts, arenas, placement and seeds."""
