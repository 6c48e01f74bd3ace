"""Residual reinforcement learning on top of the classical controllers (Stable-Baselines3).

:class:`ResidualWrapper` (and the registered ``usm_gym/TrackResidual-v1``) lets an agent learn a
correction of a classical controller of :mod:`baselines`; :mod:`agents.training` trains agents
(``usm-gym train``) with the schedules of :mod:`agents.schedules`, :mod:`agents.comparison`
compares them with the classical policies (``usm-gym evaluate``), and :func:`load_pretrained`
returns a shipped agent.
"""

from agents.pretrained import Agent, load_agent, load_pretrained
from agents.residual import ResidualWrapper, make_track_residual

__all__ = ["Agent", "ResidualWrapper", "load_agent", "load_pretrained", "make_track_residual"]
