"""Evaluation: greedy metrics and the paper's figures."""
