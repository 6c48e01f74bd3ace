"""Callbacks the hardening tests pass to ``train`` by name (with ``allowed_imports``): an
interrupt at a given step, and a record of the workers' first seeds."""

from stable_baselines3.common.callbacks import BaseCallback

SEEDS: list[list[int]] = []
"""The workers' reset seeds at each training start (:class:`RecordSeeds`)."""


class InterruptAt(BaseCallback):
    """Raise ``KeyboardInterrupt`` (as Ctrl-C would) once ``steps`` steps are done."""

    def __init__(self, steps: int) -> None:
        super().__init__()
        self.steps = steps

    def _on_step(self) -> bool:
        if self.num_timesteps >= self.steps:
            raise KeyboardInterrupt
        return True


class RecordSeeds(BaseCallback):
    """Append the seeds the workers' first episodes were reset with to :data:`SEEDS`."""

    def _on_training_start(self) -> None:
        SEEDS.append(list(self.training_env.get_attr("np_random_seed")))

    def _on_step(self) -> bool:
        return True


SCENARIOS: list[tuple[int, int]] = []
"""(updates so far, scenario seed) at each ARS iteration's start (:class:`RecordScenarios`)."""


class RecordScenarios(BaseCallback):
    """Append each iteration's (updates so far, scenario seed) to :data:`SCENARIOS` (after
    ``agents.scenarios.CommonScenarios`` in the callback list)."""

    def _on_rollout_start(self) -> None:
        from agents.scenarios import common_scenarios_wrapper

        SCENARIOS.append((self.model._n_updates, common_scenarios_wrapper(self.model)
                          .scenario_seed))

    def _on_step(self) -> bool:
        return True
