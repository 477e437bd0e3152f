"""Evolving GP and NN controllers for a fixed layout (paper sections 4-5)."""
