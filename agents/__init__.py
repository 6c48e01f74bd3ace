"""Residual reinforcement learning on top of the classical controllers (Stable-Baselines3)."""
