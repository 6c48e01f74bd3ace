"""MuJoCo's C step functions, callable from numba-compiled loops.

A control step of the env is ten physics steps, each ``added mass; mj_step2; mj_step1``
(:class:`usm_gym.water.AddedMass`). Called from Python, every one of those is a crossing into
the bindings (about 1-2 us each). Compiled code can call MuJoCo's C API directly: this module
opens the shared library that ``import mujoco`` loaded (the same file, so the same process-wide
state) and wraps ``mj_step1``, ``mj_step2`` and ``mj_factorM`` as numba first-class functions
(the Wrapper Address Protocol). They are passed to compiled code as arguments, not read as
globals, so that the compiled caller can be cached on disk like every other numba function here.
Each takes ``(model._address, data._address)``, the addresses of the ``mjModel`` and ``mjData``
structs behind the bindings' objects.

Where the library cannot be found (a build of the bindings that links MuJoCo statically, or a
layout not listed in :data:`LIBRARY_PATTERNS`) :func:`step_functions` returns None and callers
keep their Python loop.
"""

from __future__ import annotations

import ctypes
import dataclasses
import functools
from pathlib import Path

import mujoco
import numba.experimental.function_type  # noqa: F401  (registers the typing of the protocol)
from numba import types
from numba.core.types.function_type import WrapperAddressProtocol

LIBRARY_PATTERNS = ("libmujoco.so*", "libmujoco*.dylib", "mujoco.dll")
"""Where the wheels of the bindings put MuJoCo's shared library, inside the package folder."""
STEP_SIGNATURE = types.void(types.intp, types.intp)
"""``void f(const mjModel*, mjData*)``, the addresses passed as integers."""


class CFunction(WrapperAddressProtocol):
    """One ``void f(const mjModel* m, mjData* d)`` of MuJoCo's C API as a numba first-class
    function: compiled code calls it as ``f(model._address, data._address)``."""

    def __init__(self, library: ctypes.CDLL, name: str) -> None:
        self.name = name
        self._address = ctypes.cast(getattr(library, name), ctypes.c_void_p).value

    def __wrapper_address__(self) -> int:
        return self._address

    def signature(self):
        return STEP_SIGNATURE

    def __repr__(self) -> str:
        return f"CFunction({self.name!r})"


@dataclasses.dataclass(frozen=True)
class StepFunctions:
    """The C functions a compiled physics loop needs."""

    step1: CFunction
    step2: CFunction
    factor_m: CFunction


@functools.cache
def step_functions() -> StepFunctions | None:
    """MuJoCo's ``mj_step1``, ``mj_step2`` and ``mj_factorM`` from the bindings' own library, or
    None where it cannot be found or is not the version the bindings report."""
    folder = Path(mujoco.__file__).parent
    for pattern in LIBRARY_PATTERNS:
        for path in sorted(folder.glob(pattern)):
            try:
                library = ctypes.CDLL(str(path))
            except OSError:
                continue
            if not hasattr(library, "mj_step1") or library.mj_version() != mujoco.mj_version():
                continue
            return StepFunctions(
                CFunction(library, "mj_step1"),
                CFunction(library, "mj_step2"),
                CFunction(library, "mj_factorM"),
            )
    return None
