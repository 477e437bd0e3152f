"""Helpers shared by the tests (system requirements, study loading, C batches, event logs)."""
