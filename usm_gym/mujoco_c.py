"""MuJoCo's C functions, callable from numba-compiled loops.

A control step of the env is ten physics steps, each ``added mass; mj_step2; mj_step1``
(:class:`usm_gym.water.AddedMass`). Called from Python, every one of those is a crossing into
the bindings (about 1-2 us each). Compiled code can call MuJoCo's C API directly: this module
opens the shared library that ``import mujoco`` loaded (the same file, so the same process-wide
state), looks up the few functions the compiled loops need (:class:`CFunctions`: the step
stages, and the kinematics of the controller's design model) and gives numba intrinsics that
call a function through its address. The addresses are passed to compiled code as plain
integers, not baked in as globals, so the callers are cached on disk like every other numba
function here, and a call costs nothing to dispatch (numba's first-class function objects
would cost about 10 us of typing per call and argument). ``model._address`` and
``data._address`` are the addresses of the ``mjModel`` and ``mjData`` structs behind the
bindings' objects; the C signatures are those of ``mujoco/include/mujoco/mujoco.h`` in the
bindings' package.

Where the library cannot be found (a build of the bindings that links MuJoCo statically, or a
layout not listed in :data:`LIBRARY_PATTERNS`) :func:`c_functions` returns None and callers
keep their Python loop.
"""

from __future__ import annotations

import ctypes
import dataclasses
import functools
from pathlib import Path

import mujoco
from llvmlite import ir
from numba import types
from numba.core.errors import TypingError
from numba.extending import intrinsic

LIBRARY_PATTERNS = ("libmujoco.so*", "libmujoco*.dylib", "mujoco.dll")
"""Where the wheels of the bindings put MuJoCo's shared library, inside the package folder."""
NAMES = (
    "step1", "step2", "factorM", "kinematics", "comPos", "crb", "fullM", "jacSite",
    "jacSubtreeCom",
)
"""The C functions the compiled loops call, named as in MuJoCo without ``mj_``."""


@dataclasses.dataclass(frozen=True)
class CFunctions:
    """Addresses of :data:`NAMES` in MuJoCo's library, passed to compiled code as integers and
    called there with :func:`call_model_data`, :func:`call_full_m`, :func:`call_jac_site` and
    :func:`call_jac_subtree_com`."""

    step1: int
    step2: int
    factorM: int  # noqa: N815  (MuJoCo's names)
    kinematics: int
    comPos: int  # noqa: N815
    crb: int
    fullM: int  # noqa: N815
    jacSite: int  # noqa: N815
    jacSubtreeCom: int  # noqa: N815


@functools.cache
def c_functions() -> CFunctions | None:
    """:class:`CFunctions` from the bindings' own library, or None where it cannot be found or
    is not the version the bindings report."""
    folder = Path(mujoco.__file__).parent
    for pattern in LIBRARY_PATTERNS:
        for path in sorted(folder.glob(pattern)):
            try:
                library = ctypes.CDLL(str(path))
            except OSError:
                continue
            if not hasattr(library, "mj_step1") or library.mj_version() != mujoco.mj_version():
                continue
            return CFunctions(**{name: _address(library, "mj_" + name) for name in NAMES})
    return None


def _address(library: ctypes.CDLL, name: str) -> int:
    return ctypes.cast(getattr(library, name), ctypes.c_void_p).value


def _pointer_call(arguments, parameter_types):
    """Typing and code of a call through a function address: every argument an integer
    (addresses, ``array.ctypes.data``), each parameter of the C function 64 or 32 bits."""
    if not all(isinstance(argument, types.Integer) for argument in arguments):
        raise TypingError("MuJoCo C calls take integer addresses and ids")

    def codegen(context, builder, signature, args):
        parameters = [ir.IntType(bits) for bits in parameter_types]
        function = builder.inttoptr(
            args[0], ir.FunctionType(ir.VoidType(), parameters).as_pointer()
        )
        values = [
            _resize(builder, value, kind) for value, kind in zip(args[1:], parameters, strict=True)
        ]
        builder.call(function, values)

    return types.void(*arguments), codegen


def _resize(builder: ir.IRBuilder, value: ir.Value, kind: ir.IntType) -> ir.Value:
    if value.type.width > kind.width:
        return builder.trunc(value, kind)
    if value.type.width < kind.width:
        return builder.sext(value, kind)
    return value


@intrinsic
def call_model_data(typingctx, function, model, data):
    """``f(m, d)`` for ``void f(const mjModel* m, mjData* d)`` at address ``function``."""
    return _pointer_call((function, model, data), (64, 64))


@intrinsic
def call_full_m(typingctx, function, model, data, destination):
    """``void mj_fullM(const mjModel* m, const mjData* d, mjtNum* dst)``: ``d->M`` as a dense
    (nv, nv) matrix at ``destination`` (``array.ctypes.data``)."""
    return _pointer_call((function, model, data, destination), (64, 64, 64))


@intrinsic
def call_jac_site(typingctx, function, model, data, jacp, jacr, site):
    """``void mj_jacSite(const mjModel* m, const mjData* d, mjtNum* jacp, mjtNum* jacr,
    int site)``: the (3, nv) Jacobians at ``jacp`` and ``jacr``."""
    return _pointer_call((function, model, data, jacp, jacr, site), (64,) * 4 + (32,))


@intrinsic
def call_jac_subtree_com(typingctx, function, model, data, jacp, body):
    """``void mj_jacSubtreeCom(const mjModel* m, mjData* d, mjtNum* jacp, int body)``: the
    (3, nv) Jacobian of the body's subtree COM at ``jacp``."""
    return _pointer_call((function, model, data, jacp, body), (64,) * 3 + (32,))
