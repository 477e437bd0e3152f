"""Simulation: episodes, the dm-control tasks, the Gymnasium env, the simulators and traces."""
