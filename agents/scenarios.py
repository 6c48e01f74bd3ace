"""Common random numbers for random search: every candidate of one ARS iteration meets the
same episodes.

Augmented Random Search (Mania et al. 2018, sb3-contrib's ``ARS``) compares each perturbed
policy with its mirror image by the returns of a few episodes. Here the episodes differ far
more than the policies do (the ladder held at one gate scores -63 to -96 per episode on the
periodic evaluation's six, and the gates 0.25-0.75 differ by less than 1 in the mean), so
candidates that meet different trajectories and currents are compared mostly by their luck.
Evaluating all of them on the same episodes (common random numbers; the fixed scenarios of
PEGASUS, Ng & Jordan 2000) takes that luck out of the differences; a new set of episodes each
iteration keeps the search from fitting one set.

* :class:`VecCommonScenarios` (a vector-env wrapper, which the callback puts right above the
  envs themselves): while its ``scenario_seed`` is set, each ``reset()`` call seeds the envs
  with it. Inside one
  ``reset()`` call the envs' own generators then draw every later episode (SB3's automatic
  resets), and those draws do not depend on the actions (a fixed number per step), so the
  episodes after a seeded reset are the same whatever the policy does.
* :class:`CommonScenarios` (a callback, ARS only): before each iteration sets the wrapper's
  seed to one drawn from the run's seed and the iteration's index, so that the iteration's
  candidates (each of which ARS starts with a ``reset()`` call, through ``evaluate_policy``)
  meet the same ``n_eval_episodes`` episodes, and a resumed run goes on with new ones. With
  candidate workers (ARS's ``async_eval``, :mod:`agents.training` with ``n_envs`` > 1) it
  sends the same seed to every worker's wrapper through ``set_options``
  (:data:`SCENARIO_OPTION`): sb3-contrib's own ``AsyncEval.seed`` would give worker k the
  seed + k, and only for one reset, so that the candidates of different workers, and the
  later candidates of one, would meet different episodes.
"""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecEnvWrapper

SCENARIO_OPTION = "usm_gym.scenario_seed"
"""The ``set_options`` key that sets a :class:`VecCommonScenarios`'s ``scenario_seed`` (the
wrapper keeps it: the envs below never see it)."""

FIRST_SCENARIO_SEED = 1_000_000
"""Scenario seeds are drawn from [10^6, 2^31): apart from the periodic evaluation's seeds
(10,000 on) and the held-out ones (20,000 on)."""


class VecCommonScenarios(VecEnvWrapper):
    """Seed every ``reset()`` call with ``scenario_seed`` while it is set (None: pass the
    reset through unchanged, as without the wrapper)."""

    def __init__(self, venv) -> None:
        super().__init__(venv)
        self.scenario_seed: int | None = None

    def reset(self):
        if self.scenario_seed is not None:
            self.venv.seed(self.scenario_seed)
        return self.venv.reset()

    def set_options(self, options=None):
        """``{SCENARIO_OPTION: seed}`` sets ``scenario_seed`` (an int, or None); any other
        options go to the envs."""
        if isinstance(options, dict) and SCENARIO_OPTION in options:
            self.scenario_seed = options[SCENARIO_OPTION]
            return None
        return self.venv.set_options(options)

    def step_wait(self):
        return self.venv.step_wait()


def scenario_seed(run_seed: int, iteration: int) -> int:
    """The seed of an iteration's episodes: a function of the run's seed and the iteration's
    index alone (so a resumed run draws what the uninterrupted one would have)."""
    state = np.random.SeedSequence([run_seed, iteration]).generate_state(1)[0]
    return FIRST_SCENARIO_SEED + int(state) % (2**31 - FIRST_SCENARIO_SEED)


def common_scenarios_wrapper(model) -> VecCommonScenarios:
    """The :class:`VecCommonScenarios` of ``model``'s training env; if it has none, one is put
    right above the envs themselves (below VecNormalize and the other wrappers, so that the
    model and its callbacks keep the env objects they hold)."""
    outer, venv = None, model.get_env()
    while isinstance(venv, VecEnvWrapper) and not isinstance(venv, VecCommonScenarios):
        outer, venv = venv, venv.venv
    if isinstance(venv, VecCommonScenarios):
        return venv
    wrapper = VecCommonScenarios(venv)
    if outer is None:
        model.env = wrapper
    else:
        outer.venv = wrapper
    return wrapper


class CommonScenarios(BaseCallback):
    """Before each ARS iteration (``on_rollout_start``), seed the training env's resets with
    :func:`scenario_seed` of the run's seed and the number of updates so far (and, with
    candidate workers, every worker's wrapper)."""

    algorithms = ("ars",)

    def _on_training_start(self) -> None:
        self.wrapper = common_scenarios_wrapper(self.model)
        self.workers = self.locals.get("async_eval")  # ARS.learn's: None in one process

    def _on_rollout_start(self) -> None:
        self.wrapper.scenario_seed = scenario_seed(self.model.seed or 0, self.model._n_updates)
        if self.workers is not None:
            self.workers.set_options({SCENARIO_OPTION: self.wrapper.scenario_seed})
        self.logger.record("schedule/scenario_seed", self.wrapper.scenario_seed)

    def _on_training_end(self) -> None:
        self.wrapper.scenario_seed = None

    def _on_step(self) -> bool:
        return True
