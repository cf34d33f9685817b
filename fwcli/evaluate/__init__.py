"""Evaluation: the episode runner, the worker pool with resume, and the metrics."""
