"""Perception: the StarNet-style depth encoder, RGB rendering, monocular depth, depth error model."""
