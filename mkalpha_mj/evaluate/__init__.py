"""Scoring controllers: the evaluator, its fitness cache, rollouts, unseen tests and motion scores."""
