"""Hyperparameters of ``usm-gym train``: the shipped files, the valid value of every key, and
the parsing of values that name Python objects.

No hyperparameter runs code. ``policy_kwargs`` and ``normalize`` are read by a literal parser
(numbers, strings, lists, dicts, ``dict(...)``, and the activation functions and optimisers of
:data:`POLICY_OBJECTS` by name); schedules are named (``lin_<number>``, :data:`SCHEDULES`);
``callback`` imports only usm-gym's own modules (:data:`TRUSTED_CALLBACK_PACKAGES`) unless the
user names another module on the command line (``--allow-import MODULE``).
"""

from __future__ import annotations

import ast
import inspect
import math
from collections.abc import Callable, Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Any

from usm_gym.validation import did_you_mean

ALGORITHMS = ("ppo", "sac", "td3", "ars")
"""SB3's PPO, SAC and TD3, and sb3-contrib's ARS (random search over the policy's weights)."""
RUN_KEYS = (
    "n_envs", "n_timesteps", "policy", "normalize", "noise_type", "noise_std", "callback"
)
"""Hyperparameter keys that are not the algorithm's constructor arguments (rl-zoo3's): how many
envs, the budget (``usm-gym train`` takes it from ``--timesteps``), the policy class, VecNormalize
options, action noise and callbacks (rl-zoo3's ``callback``: a ``module.Class`` path, a
``{path: kwargs}`` dict or a list of them; usm-gym's schedules are in :mod:`agents.schedules`).
Every other key must be an argument of the SB3 algorithm."""
NOT_CONSTRUCTOR_ARGUMENTS = (
    "self", "env", "seed", "device", "verbose", "tensorboard_log", "_init_setup_model",
    "action_noise", "replay_buffer_class", "rollout_buffer_class",
)
"""Constructor arguments that ``usm-gym train`` sets itself, or that take Python objects a
hyperparameter file cannot hold (action noise: ``noise_type`` and ``noise_std``)."""
NOISE_TYPES = ("normal",)

INF = math.inf
RANGES: dict[str, tuple[float, float, bool]] = {
    "learning_rate": (0.0, INF, True),
    "gamma": (0.0, 1.0, False),
    "gae_lambda": (0.0, 1.0, False),
    "tau": (0.0, 1.0, False),
    "clip_range": (0.0, INF, True),
    "clip_range_vf": (0.0, INF, True),
    "n_steps": (1, INF, False),
    "batch_size": (1, INF, False),
    "n_epochs": (1, INF, False),
    "ent_coef": (0.0, INF, False),
    "target_entropy": (-INF, INF, False),
    "vf_coef": (0.0, INF, False),
    "max_grad_norm": (0.0, INF, True),
    "target_kl": (0.0, INF, True),
    "buffer_size": (1, INF, False),
    "learning_starts": (0, INF, False),
    "train_freq": (1, INF, False),
    "policy_delay": (1, INF, False),
    "target_policy_noise": (0.0, INF, False),
    "target_noise_clip": (0.0, INF, False),
    "target_update_interval": (1, INF, False),
    "sde_sample_freq": (-1, INF, False),
    "stats_window_size": (1, INF, False),
    "n_delta": (1, INF, False),
    "n_top": (1, INF, False),
    "delta_std": (0.0, INF, True),
    "n_eval_episodes": (1, INF, False),
    "noise_std": (0.0, INF, False),
    "n_envs": (1, INF, False),
}
"""(low, high, whether low is excluded) of each numeric hyperparameter, an integer where low
is one; ``gradient_steps`` is at least 1 or -1 (as many as environment steps), ``n_top`` at most
``n_delta``."""
SCHEDULES = {"lin": "a linear decay from the number to 0 over the run (rl-zoo3's lin_<number>)"}
"""Named schedules a ``learning_rate``, ``clip_range`` or ``delta_std`` may be."""
SCHEDULED_KEYS = ("learning_rate", "clip_range", "delta_std")
POLICY_OBJECTS = {
    **{f"nn.{name}": ("torch.nn", name) for name in (
        "ReLU", "Tanh", "ELU", "LeakyReLU", "SiLU", "GELU", "Sigmoid", "Softplus", "Identity"
    )},
    **{f"th.optim.{name}": ("torch.optim", name) for name in ("Adam", "AdamW", "RMSprop", "SGD")},
}
"""The Python objects a ``policy_kwargs`` value may name (``nn.Tanh``; ``th.`` and ``torch.``
prefixes are the same names), and where they live."""
OBJECT_KEYS = ("activation_fn", "optimizer_class")
"""``policy_kwargs`` keys whose string value in a YAML mapping names a :data:`POLICY_OBJECTS`."""
BUFFER_KWARGS = ("rollout_buffer_kwargs", "replay_buffer_kwargs")
"""Hyperparameters that are a dict of keyword arguments (of SB3's buffers)."""
NORMALIZE_OPTIONS = ("norm_obs", "norm_reward", "clip_obs", "clip_reward", "gamma", "epsilon")
"""The VecNormalize options a ``normalize`` hyperparameter may give."""
TRUSTED_CALLBACK_PACKAGES = ("agents",)
"""Packages whose modules a ``callback`` may import without ``--allow-import``."""


class TrainingError(ValueError):
    """A user error in a training request (bad name, mismatching resume, corrupt checkpoint)."""


def algorithm_class(algo: str):
    """The SB3 (or sb3-contrib) class of ``algo``, one of :data:`ALGORITHMS`."""
    from sb3_contrib import ARS
    from stable_baselines3 import PPO, SAC, TD3

    return {"ppo": PPO, "sac": SAC, "td3": TD3, "ars": ARS}[algo]


def load_hyperparameters(
    algo: str, env_id: str = "usm_gym/TrackResidual-v1", path: Path | None = None
) -> dict:
    """The ``env_id`` section of ``agents/hyperparams/<algo>.yml`` (or of the file ``path``, in
    the same format), the file rl-zoo3 reads too (one section per env id).

    Raises:
        TrainingError: for an unknown algorithm, an unreadable file or an env id without a
            section.
    """
    import yaml

    if algo not in ALGORITHMS:
        raise TrainingError(f"unknown algorithm {algo!r}; valid: {list(ALGORITHMS)}")
    try:
        if path is None:
            text = resources.files("agents").joinpath("hyperparams", f"{algo}.yml").read_text()
        else:
            text = Path(path).read_text()
        sections = yaml.safe_load(text)
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as error:
        raise TrainingError(f"cannot read the hyperparameter file {path}: {error}") from None
    if not isinstance(sections, dict):
        raise TrainingError(f"{path} is not a hyperparameter file (sections by env id)")
    if env_id not in sections:
        raise TrainingError(f"{algo}.yml has no section {env_id!r}; it has {sorted(sections)}")
    if not isinstance(sections[env_id], dict):
        raise TrainingError(f"section {env_id!r} of {path or algo + '.yml'} is not a mapping")
    return dict(sections[env_id])


def constructor_arguments(algo: str) -> dict[str, inspect.Parameter]:
    """The algorithm's constructor arguments that a hyperparameter may set."""
    parameters = inspect.signature(algorithm_class(algo)).parameters
    return {k: p for k, p in parameters.items() if k not in NOT_CONSTRUCTOR_ARGUMENTS}


def check_hyperparameters(algo: str, hyperparameters: dict) -> None:
    """Refuse keys that are neither the algorithm's constructor arguments nor
    :data:`RUN_KEYS` (listing the valid ones), values of the wrong type, numbers outside
    :data:`RANGES`, and ``policy_kwargs`` or ``normalize`` that do not parse.

    Raises:
        TrainingError: naming the key and what it must be.
    """
    arguments = constructor_arguments(algo)
    valid = sorted(set(arguments) | set(RUN_KEYS))
    unknown = sorted(set(hyperparameters) - set(valid))
    if unknown:
        raise TrainingError(
            f"unknown {algo} hyperparameters {unknown}{did_you_mean(unknown, valid)} (usm-gym "
            f"train handles no rl-zoo3 wrappers); valid: {valid}"
        )
    for key, value in hyperparameters.items():
        default = {"n_envs": 1, "noise_std": 0.1}.get(key)
        default = arguments[key].default if key in arguments else default
        _check_value(key, value, default)
    policy = hyperparameters.get("policy", "MlpPolicy")
    aliases = sorted(algorithm_class(algo).policy_aliases)
    if policy not in aliases:
        raise TrainingError(f"unknown {algo} policy {policy!r}; valid: {aliases}")
    n_top, n_delta = hyperparameters.get("n_top"), hyperparameters.get("n_delta", 8)
    if n_top is not None and n_top > n_delta:
        raise TrainingError(f"hyperparameter n_top ({n_top}) must be at most n_delta ({n_delta})")
    noise = hyperparameters.get("noise_type")
    if noise is not None and noise not in NOISE_TYPES:
        raise TrainingError(f"unknown noise_type {noise!r}; valid: {list(NOISE_TYPES)}")
    normalize_options(hyperparameters.get("normalize"))
    parse_policy_kwargs(hyperparameters.get("policy_kwargs"))


def _check_value(key: str, value: Any, default: Any) -> None:
    """One hyperparameter against its default's type and :data:`RANGES`."""
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise TrainingError(f"hyperparameter {key} must be True or False, got {value!r}")
        return
    if key in SCHEDULED_KEYS and isinstance(value, str):
        schedule_value(key, value)
        return
    if key in ("ent_coef", "target_entropy") and isinstance(value, str) and isinstance(
        default, str
    ):  # SAC's "auto"
        _automatic_entropy(key, value)
        return
    if key in BUFFER_KWARGS:
        if value is not None and not (isinstance(value, dict)
                                      and all(isinstance(name, str) for name in value)):
            raise TrainingError(f"hyperparameter {key} must be a dict of keyword arguments, "
                                f"got {value!r}")
        return
    if key == "train_freq" and isinstance(value, list | tuple):  # SB3's (n, "step")
        if len(value) != 2 or value[1] not in ("step", "episode"):
            raise TrainingError(f"hyperparameter train_freq must be n or [n, 'step' or "
                                f"'episode'], got {value!r}")
        value = value[0]
    elif not isinstance(default, int | float) and key not in RANGES:
        return  # not a numeric argument (None, a class, a dict, a string)
    if value is None and default is None:
        return
    number = isinstance(value, int | float) and not isinstance(value, bool)
    low, high, strict = RANGES.get(key, (-INF, INF, False))
    integer = isinstance(low, int) if key in RANGES else isinstance(default, int)
    if integer and not (number and math.isfinite(value) and float(value).is_integer()):
        raise TrainingError(f"hyperparameter {key} must be an integer, got {value!r}")
    if not (number and math.isfinite(value)):
        raise TrainingError(f"hyperparameter {key} must be a finite number, got {value!r}")
    if key == "gradient_steps":
        if value != -1 and value < 1:
            raise TrainingError(f"hyperparameter gradient_steps must be >= 1 or -1, got {value}")
        return
    if (value <= low if strict else value < low) or value > high:
        bound = f"> {low}" if strict else f">= {low}"
        limits = bound if high == INF else f"{bound} and <= {high}"
        raise TrainingError(f"hyperparameter {key} must be {limits}, got {value!r}")


def _automatic_entropy(key: str, text: str) -> None:
    """SAC's ``ent_coef`` (``"auto"`` or ``"auto_<initial value > 0>"``) or ``target_entropy``
    (``"auto"``)."""
    _, separator, number = text.partition("_")
    try:
        valid = text == "auto" or (key == "ent_coef" and text.startswith("auto_")
                                   and separator and 0.0 < float(number) < INF)
    except ValueError:
        valid = False
    if not valid:
        forms = "'auto' or 'auto_<number > 0>'" if key == "ent_coef" else "'auto'"
        raise TrainingError(f"hyperparameter {key} must be a number or {forms}, got {text!r}")


def schedule_value(key: str, text: str) -> float:
    """The starting value of a named schedule ``lin_<number>`` (:data:`SCHEDULES`).

    Raises:
        TrainingError: for another name, or a number that is not finite and > 0.
    """
    name, _, number = text.partition("_")
    try:
        start = float(number)
    except ValueError:
        start = math.nan
    if name not in SCHEDULES or not (math.isfinite(start) and start > 0.0):
        raise TrainingError(
            f"hyperparameter {key} must be a number or a schedule "
            f"{[name + '_<number > 0>' for name in SCHEDULES]}, got {text!r}"
        )
    return start


def make_schedule(key: str, text: str) -> Callable[[float], float]:
    """SB3's schedule (of the progress remaining, 1 to 0) of ``lin_<number>``."""
    from stable_baselines3.common.utils import LinearSchedule

    return LinearSchedule(schedule_value(key, text), 0.0, 1.0)


def normalize_options(value: object) -> dict | None:
    """VecNormalize's options from a ``normalize`` hyperparameter: None or False (none), True
    (SB3's defaults), a mapping (a YAML one) or a string of a dict literal (rl-zoo3's files)
    of :data:`NORMALIZE_OPTIONS`.

    Raises:
        TrainingError: for another value, an unknown option or a bad option value.
    """
    if value is None or value is False:
        return None
    if value is True:
        return {}
    options = value
    if isinstance(value, str):
        try:
            options = ast.literal_eval(value)
        except (ValueError, SyntaxError, MemoryError, RecursionError):
            options = None
    if not isinstance(options, Mapping):
        raise TrainingError(f"hyperparameter normalize must be True, False or a dict of "
                            f"{list(NORMALIZE_OPTIONS)}, got {value!r}")
    unknown = sorted(set(options) - set(NORMALIZE_OPTIONS))
    if unknown:
        raise TrainingError(
            f"unknown normalize options {unknown}; valid: {list(NORMALIZE_OPTIONS)}")
    checked = dict(options)
    for key in ("norm_obs", "norm_reward"):
        if key in checked and not isinstance(checked[key], bool):
            raise TrainingError(f"normalize option {key} must be True or False, "
                                f"got {checked[key]!r}")
    for key, strict, high in (("clip_obs", True, INF), ("clip_reward", True, INF),
                              ("epsilon", True, INF), ("gamma", False, 1.0)):
        if key in checked:
            number = checked[key]
            if (isinstance(number, bool) or not isinstance(number, int | float)
                    or not math.isfinite(number) or number < 0.0 or (strict and number == 0.0)
                    or number > high):
                raise TrainingError(f"normalize option {key} must be a finite number "
                                    f"{'> 0' if strict else 'in [0, 1]'}, got {number!r}")
            checked[key] = float(number)
    return checked


def parse_policy_kwargs(value: object) -> dict | None:
    """``policy_kwargs`` as a dict: a mapping (a YAML one; string values of
    :data:`OBJECT_KEYS` name :data:`POLICY_OBJECTS`) or a string in rl-zoo3's format,
    ``dict(net_arch=[64, 64], activation_fn=nn.Tanh)``, read by a literal parser that runs no
    code.

    Raises:
        TrainingError: for another value, an expression beyond literals, ``dict(...)`` and the
            named objects, or a name not in :data:`POLICY_OBJECTS` (the valid ones listed).
    """
    if value is None:
        return None
    if isinstance(value, str):
        try:
            tree = ast.parse(value, mode="eval")
        except (SyntaxError, ValueError, MemoryError, RecursionError) as error:
            raise TrainingError(f"hyperparameter policy_kwargs does not parse: {error}") from None
        value = _literal(tree.body)
    elif isinstance(value, Mapping):
        value = {key: _policy_object(item) if key in OBJECT_KEYS and isinstance(item, str)
                 else item for key, item in value.items()}
    if not isinstance(value, dict) or not all(isinstance(key, str) for key in value):
        raise TrainingError(f"hyperparameter policy_kwargs must be a dict, got {value!r}")
    return value


def _literal(node: ast.AST) -> Any:
    """The value of a literal expression (see :func:`parse_policy_kwargs`)."""
    if isinstance(node, ast.Constant):
        return node.value
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
        operand = _literal(node.operand)
        if isinstance(operand, int | float) and not isinstance(operand, bool):
            return -operand if isinstance(node.op, ast.USub) else operand
    if isinstance(node, ast.List | ast.Tuple):
        items = [_literal(item) for item in node.elts]
        return items if isinstance(node, ast.List) else tuple(items)
    if isinstance(node, ast.Dict) and None not in node.keys:
        return {_literal(key): _literal(item) for key, item in zip(node.keys, node.values,
                                                                    strict=True)}
    if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "dict"
            and not node.args and all(keyword.arg for keyword in node.keywords)):
        return {keyword.arg: _literal(keyword.value) for keyword in node.keywords}
    if isinstance(node, ast.Name | ast.Attribute):
        return _policy_object(_dotted(node))
    raise TrainingError(
        f"hyperparameter policy_kwargs: {ast.unparse(node)!r} is not a literal, dict(...) or "
        f"a name of {sorted(POLICY_OBJECTS)}"
    )


def _dotted(node: ast.AST) -> str:
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        return f"{_dotted(node.value)}.{node.attr}"
    raise TrainingError(f"hyperparameter policy_kwargs: {ast.unparse(node)!r} is not a name")


def _policy_object(name: str) -> Any:
    """The object :data:`POLICY_OBJECTS` names (``th.nn.X``, ``torch.nn.X`` are ``nn.X``)."""
    import importlib

    short = name.removeprefix("torch.").removeprefix("th.")
    key = short if short.startswith("nn.") else f"th.{short}"
    if key not in POLICY_OBJECTS:
        raise TrainingError(f"hyperparameter policy_kwargs: unknown name {name!r}; valid: "
                            f"{sorted(POLICY_OBJECTS)}")
    module, attribute = POLICY_OBJECTS[key]
    return getattr(importlib.import_module(module), attribute)


def model_kwargs(algo: str, hyperparameters: Mapping[str, Any], action_size: int) -> dict:
    """The SB3 constructor kwargs of checked hyperparameters (rl-zoo3's conventions: integers
    written as floats, ``policy_kwargs`` parsed, named schedules, action noise)."""
    import numpy as np

    arguments = constructor_arguments(algo)
    kwargs = {}
    for key, value in hyperparameters.items():
        if key in RUN_KEYS:
            continue
        default = arguments[key].default
        integer = isinstance(default, int) and not isinstance(default, bool)
        kwargs[key] = int(value) if integer and isinstance(value, float) else value  # 2e5
        if key in SCHEDULED_KEYS and isinstance(value, str):
            kwargs[key] = make_schedule(key, value)
    if "policy_kwargs" in kwargs:
        kwargs["policy_kwargs"] = parse_policy_kwargs(kwargs["policy_kwargs"])
    if "noise_type" in hyperparameters:
        from stable_baselines3.common.noise import NormalActionNoise

        std = float(hyperparameters.get("noise_std", 0.1))
        kwargs["action_noise"] = NormalActionNoise(np.zeros(action_size),
                                                   std * np.ones(action_size))
    return kwargs


def check_callbacks(algo: str, env_id: str, spec: object,
                    allowed_imports: Sequence[str] = ()) -> None:
    """Refuse a ``callback`` entry that does not build (:func:`make_callbacks`), a schedule for
    another algorithm (its ``algorithms``) or a residual schedule on another env."""
    from agents.residual_config import RESIDUAL_ENV_ID

    for callback in make_callbacks(spec, allowed_imports):
        name = type(callback).__name__
        algorithms = getattr(callback, "algorithms", None)
        if algorithms is not None and algo not in algorithms:
            raise TrainingError(f"callback {name} works with {list(algorithms)}, not {algo}")
        if getattr(callback, "residual_env", False) and env_id != RESIDUAL_ENV_ID:
            raise TrainingError(f"callback {name}: its schedules need {RESIDUAL_ENV_ID}, "
                                f"not {env_id}")


def make_callbacks(spec: object, allowed_imports: Sequence[str] = ()) -> list:
    """The callbacks of a hyperparameter ``callback`` entry, in rl-zoo3's format (a
    ``module.Class`` path, a ``{path: kwargs}`` dict, or a list of them; None: none). A module
    is imported only if it is in :data:`TRUSTED_CALLBACK_PACKAGES` or ``allowed_imports`` (a
    name there allows its submodules too): importing a module runs its code.

    Raises:
        TrainingError: for another format, a module not allowed (before it is imported), a
            path that is not a callback class, or kwargs the class refuses.
    """
    import importlib

    from stable_baselines3.common.callbacks import BaseCallback

    entries = [] if spec is None else spec if isinstance(spec, list) else [spec]
    callbacks = []
    for entry in entries:
        if isinstance(entry, str):
            path, kwargs = entry, {}
        elif isinstance(entry, dict) and len(entry) == 1:
            path, kwargs = next(iter(entry.items()))
        else:
            raise TrainingError(f"hyperparameter callback: {entry!r} is neither 'module.Class' "
                                "nor {'module.Class': {kwargs}}")
        if not isinstance(path, str) or not (kwargs is None or isinstance(kwargs, dict)):
            raise TrainingError(f"hyperparameter callback: {entry!r} is neither 'module.Class' "
                                "nor {'module.Class': {kwargs}}")
        module_name, _, name = path.rpartition(".")
        trusted = (*TRUSTED_CALLBACK_PACKAGES, *allowed_imports)
        if not any(module_name == root or module_name.startswith(root + ".")
                   for root in trusted):
            raise TrainingError(
                f"hyperparameter callback {path!r}: module {module_name or path!r} is not "
                f"imported, since importing runs its code; usm-gym's own are under "
                f"{list(TRUSTED_CALLBACK_PACKAGES)} (schedules: agents.schedules), and "
                f"--allow-import {module_name or 'MODULE'} allows another"
            )
        try:
            cls = getattr(importlib.import_module(module_name), name)
        except (ImportError, AttributeError, ValueError):
            raise TrainingError(f"hyperparameter callback: no class {path!r} "
                                "(usm-gym's schedules: agents.schedules)") from None
        if not (isinstance(cls, type) and issubclass(cls, BaseCallback)):
            raise TrainingError(f"hyperparameter callback: {path} is not an SB3 callback class")
        try:
            callbacks.append(cls(**(kwargs or {})))
        except (TypeError, ValueError) as error:
            raise TrainingError(f"hyperparameter callback {path}: {error}") from None
    return callbacks
