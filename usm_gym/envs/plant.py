"""A USM env's plant, which may differ from the design model: ``plant_mismatch`` drawn per
episode (:mod:`usm_gym.plant_mismatch`)."""

from __future__ import annotations

import numpy as np

from usm_gym.plant_mismatch import (
    SENSOR_BIASES,
    PlantDraw,
    PlantParameters,
    draw_plant,
    resolve_mismatch,
)
from usm_gym.water import AddedMass


class PlantMismatch:
    """A mixin of :class:`~usm_gym.envs.USMEnv`: the plant of each episode (``self.plant``, a
    :class:`~usm_gym.plant_mismatch.PlantDraw`; ``info["plant"]`` its values)."""

    def _setup_plant(self, setting: object, added_mass: AddedMass | None) -> None:
        """Check ``plant_mismatch`` and keep the model's nominal fields (after the model and
        its ``added_mass`` are built)."""
        self.plant_mismatch = resolve_mismatch(setting)
        self.plant = PlantDraw.nominal()
        self._biased = False
        self._plant_parameters = None
        if self.plant_mismatch is not None:
            self._plant_parameters = PlantParameters(self.model, added_mass)

    def _draw_plant(self) -> None:
        """This episode's plant, from a generator spawned from the env's (so the episode's
        other draws, trajectory, current and noise, are those of the nominal plant's episode
        with the same seed), written into the model; nothing without a mismatch."""
        if self._plant_parameters is None:
            return
        rng = self.np_random.spawn(1)[0]
        self._set_plant(draw_plant(self.plant_mismatch, rng))

    def _set_plant(self, plant: PlantDraw) -> None:
        """Write ``plant`` into the model (a reset's draw, or a copy's restored episode)."""
        self.plant = plant
        self._biased = any(plant.values[name].any() for name in SENSOR_BIASES)
        self._plant_parameters.apply(self.model, self.data, plant)

    def _add_sensor_biases(self, observation: np.ndarray) -> None:
        """The plant's constant sensor offsets, added to the observation in place."""
        for name, group in SENSOR_BIASES.items():
            observation[self.observation_structure[group]] += self.plant.values[name]
