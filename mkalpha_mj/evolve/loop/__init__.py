"""The steady-state loop shared by every search: its contract types, state, checkpoints and observers."""
