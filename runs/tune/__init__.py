"""Gain tuning: the Optuna study and its result files."""
