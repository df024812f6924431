"""Experiment layer: configs and presets, the training loop, evaluation, checkpoints, logs."""
