"""Plumbing shared by every layer: safe file output, overrides, lifecycle, progress and MuJoCo's log."""
