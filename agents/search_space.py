"""A sweep's search space (``usm-gym tune --space``): its YAML file, its checks, and Ray
Tune's form of it. The space has two optional sections, ``hyperparameters`` and
``env_kwargs``; each value is a constant or one of ``{grid: [...]}``, ``{choice: [...]}``,
``{uniform: [low, high]}``, ``{loguniform: [low, high]}``, ``{randint: [low, high]}``."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from agents.hyperparameters import TrainingError

DISTRIBUTIONS = ("grid", "choice", "uniform", "loguniform", "randint")
SECTIONS = ("hyperparameters", "env_kwargs")


def load_space(path: Path) -> dict:
    """The search space from a YAML file.

    Raises:
        TrainingError: for an unreadable file or one that is not a mapping of the sections.
    """
    import yaml

    try:
        space = yaml.safe_load(Path(path).read_text()) or {}
    except (OSError, yaml.YAMLError) as error:
        raise TrainingError(f"cannot read the search space {path}: {error}") from None
    if not isinstance(space, dict):
        raise TrainingError(f"the search space {path} must map {list(SECTIONS)} to keys")
    return space


def param_space(space: dict, seeds: int) -> dict:
    """Tune's search space: each section's distributions, and a grid over the seeds."""
    from ray import tune

    makers = {
        "grid": tune.grid_search,
        "choice": tune.choice,
        "uniform": lambda bounds: tune.uniform(*bounds),
        "loguniform": lambda bounds: tune.loguniform(*bounds),
        "randint": lambda bounds: tune.randint(*bounds),
    }
    converted: dict[str, Any] = {"seed": tune.grid_search(list(range(seeds)))}
    for section in SECTIONS:
        values = {}
        for key, value in space.get(section, {}).items():
            if isinstance(value, dict):
                (kind, argument), = value.items()
                values[key] = makers[kind](argument)
            else:
                values[key] = value
        converted[section] = values
    return converted


def check_space(space: dict) -> None:
    unknown = sorted(set(space) - set(SECTIONS))
    if unknown:
        raise TrainingError(f"unknown search-space sections {unknown}; valid: {list(SECTIONS)}")
    for section in SECTIONS:
        entries = space.get(section, {})
        if not isinstance(entries, dict):
            raise TrainingError(f"search-space section {section!r} must map keys to values")
        for key, value in entries.items():
            if not isinstance(value, dict):
                continue
            if len(value) != 1 or next(iter(value)) not in DISTRIBUTIONS:
                raise TrainingError(
                    f"{section}.{key}: a distribution is one of {list(DISTRIBUTIONS)} with its "
                    f"argument, got {value!r}"
                )
            (kind, argument), = value.items()
            if not isinstance(argument, list) or not argument:
                raise TrainingError(f"{section}.{key}: {kind} needs a list, got {argument!r}")
            if kind in ("uniform", "loguniform", "randint"):
                _check_bounds(f"{section}.{key}", kind, argument)


def _check_bounds(name: str, kind: str, bounds: list) -> None:
    """[low, high] of a range distribution: finite numbers (integers for randint), low < high,
    low > 0 for loguniform."""
    numbers = all(isinstance(b, int | float) and not isinstance(b, bool) and math.isfinite(b)
                  for b in bounds)
    integers = all(isinstance(b, int) and not isinstance(b, bool) for b in bounds)
    if len(bounds) != 2 or not numbers or (kind == "randint" and not integers):
        kinds = "integers" if kind == "randint" else "finite numbers"
        raise TrainingError(f"{name}: {kind} needs [low, high] of {kinds}, got {bounds}")
    low, high = bounds
    if not low < high:
        raise TrainingError(f"{name}: {kind} needs low < high, got {bounds}")
    if kind == "loguniform" and low <= 0:
        raise TrainingError(f"{name}: loguniform needs low > 0, got {bounds}")


def edge_examples(space: dict) -> list[dict]:
    """Configurations that between them hold every value a trial can get at the edges: each
    grid or choice value, each range's low bound and its high bound (randint's high is
    exclusive: high - 1) and, for a continuous range, a value inside it (a float, which an
    integer kwarg refuses), one key varied at a time from the first values."""
    first = {section: _first_values(space.get(section, {})) for section in SECTIONS}
    examples = [first]
    for section in SECTIONS:
        for key, value in space.get(section, {}).items():
            if not isinstance(value, dict):
                continue
            (kind, argument), = value.items()
            if kind in ("grid", "choice"):
                values = argument[1:]
            elif kind == "randint":
                values = [argument[1] - 1]
            else:  # a continuous range: its high bound and a float inside it
                low, high = argument
                values = [high, (low + high) / 2 if kind == "uniform" else math.sqrt(low * high)]
            for item in values:
                examples.append({**first, section: {**first[section], key: item}})
    return examples


def _first_values(entries: dict) -> dict:
    """A representative configuration: each distribution's first value (its low bound)."""
    first = {}
    for key, value in entries.items():
        if isinstance(value, dict):
            (kind, argument), = value.items()
            first[key] = argument[0]
            if kind == "randint":
                first[key] = int(argument[0])
        else:
            first[key] = value
    return first
