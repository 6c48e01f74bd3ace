"""The water around the USM: strip-theory added mass applied implicitly, and cross-flow drag.

MuJoCo's ellipsoid fluid model (on every link's ``fluidshape="ellipsoid"`` geom) applies drag,
lift and the velocity-dependent part of the added-mass force (Kirchhoff's equations, Fossen 2011,
"Handbook of Marine Craft Hydrodynamics and Motion Control", section 6.3), but not the part
proportional to acceleration, -M_A nu_dot: a body pushed from rest accelerates at F/m. This module
supplies the missing term so that the motion satisfies

    (M(q) + M_A(q)) qacc = forces - sum_i J_i^T M_A,i (Jdot_i qvel)

within every physics step: :class:`AddedMass` adds M_A(q) = sum_i J_i^T M_A,i J_i into MuJoCo's
mass matrix between ``mj_step1`` and ``mj_step2`` and refactors it, so that the Euler step
(with its implicit joint damping) integrates with the full inertia; the acceleration bias
J_dot qvel goes into ``qfrc_passive`` with the fluid's other forces. Nothing lags a step,
which keeps it stable although M_A is about as large as the links' own masses.

Strip theory per link (Newman 1977, "Marine Hydrodynamics", section 4.13; a circular section
of radius r entrains rho pi r^2 per unit length), in the link's geom frame (z along the link):
lateral (x, y) added mass C_a rho pi r^2 L, pitch and yaw about the link's centre
C_a rho pi r^2 L^3 / 12, axial and roll zero. The same numbers replace the ellipsoid model's own
virtual mass and inertia (``geom_fluid[6:12]``), so the velocity-dependent and the
acceleration-dependent parts describe one fluid and body-plus-fluid kinetic energy is conserved.

Cross-flow drag: a circular cylinder of diameter D and length L across a flow U feels
1/2 rho C_D D L U^2; for the hull's Reynolds numbers (0.17 m at 0.1-1 m/s, Re about 2e4-2e5)
published values are C_D = 1.0-1.2 (White, "Fluid Mechanics", Fig. 7.16). The ellipsoid model's
cross-flow force on a cylinder's equivalent ellipsoid is rho C_blunt (pi r L / 2) U^2, so
C_blunt = 2 C_D / pi (MuJoCo's default C_blunt 0.5 amounts to C_D = 0.79).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence

import mujoco
import numba
import numpy as np

from usm_gym import mjcf, mujoco_c
from usm_gym.spatial import cross, skew
from usm_gym.validation import as_bool, as_finite_number

DEFAULT_ADDED_MASS_COEFFICIENT = 1.0
"""C_a of a circular cylinder in potential flow (Newman 1977, section 4.13)."""
DEFAULT_DRAG_COEFFICIENT = 1.2
"""Cross-flow C_D of a circular cylinder at subcritical Reynolds numbers (White, Fig. 7.16)."""
_BLUNT = 0  # index of the blunt drag coefficient in fluidcoef / geom_fluid[1:6]
DRAG_AND_LIFT_COEFFICIENTS = slice(1, 6)
"""geom_fluid's drag and lift coefficients (blunt, slender and angular drag, Kutta and Magnus
lift): forces quadratic in the velocity through the water, so with zero slope at rest."""
FLUID_VIRTUAL_INERTIA = slice(6, 12)
"""geom_fluid's virtual mass (3) and inertia (3) per unit density."""


@dataclasses.dataclass(frozen=True)
class WaterModel:
    """The water's inertia and drag (see the module docstring for the sources).

    Attributes:
        added_mass: strip-theory added mass, applied implicitly (:class:`AddedMass`); False
            removes the fluid's inertia entirely (velocity terms included).
        added_mass_coefficient: C_a, scaling the lateral added mass rho pi r^2 L (0-2).
        drag_coefficient: cross-flow C_D of each link as a circular cylinder (0-3).
        drag_and_lift: False leaves only the water's inertia (an ideal fluid: no drag, lift or
            viscous resistance), which isolates what the added mass does.
    """

    added_mass: bool = True
    added_mass_coefficient: float = DEFAULT_ADDED_MASS_COEFFICIENT
    drag_coefficient: float = DEFAULT_DRAG_COEFFICIENT
    drag_and_lift: bool = True

    def __post_init__(self) -> None:
        for name in ("added_mass", "drag_and_lift"):
            object.__setattr__(self, name, as_bool(getattr(self, name), name))
        for name, top in (("added_mass_coefficient", 2.0), ("drag_coefficient", 3.0)):
            value = as_finite_number(getattr(self, name), name, minimum=0.0, maximum=top)
            object.__setattr__(self, name, value)


def strip_theory_added_inertia(
    radius: np.ndarray, length: np.ndarray, coefficient: float, density: float
) -> tuple[np.ndarray, np.ndarray]:
    """Lateral added mass C_a rho pi r^2 L [kg] and pitch/yaw added inertia about the centre
    m_A L^2 / 12 [kg m^2] of circular cylinders (Newman 1977, section 4.13), elementwise."""
    mass = coefficient * density * math.pi * np.asarray(radius) ** 2 * np.asarray(length)
    return mass, mass * np.asarray(length) ** 2 / 12.0


def link_added_inertia(
    model: mujoco.MjModel,
    coefficient: float,
    density: float,
    geom_names: Sequence[str] = mjcf.LINK_NAMES,
) -> tuple[np.ndarray, np.ndarray]:
    """Strip-theory lateral added mass [kg] and pitch/yaw added inertia about each link's centre
    [kg m^2], one per geom (the USM's nine links by default), from each cylinder's radius and
    length."""
    geoms = [model.geom(name).id for name in geom_names]
    if np.any(model.geom_type[geoms] != mujoco.mjtGeom.mjGEOM_CYLINDER):
        raise ValueError("every link's fluid geom must be a cylinder")
    radius, length = model.geom_size[geoms, 0], 2.0 * model.geom_size[geoms, 1]
    return strip_theory_added_inertia(radius, length, coefficient, density)


def blunt_coefficient(drag_coefficient: float) -> float:
    """The ellipsoid model's blunt drag coefficient that gives a cylinder the cross-flow drag
    1/2 rho C_D D L U^2: C_blunt = 2 C_D / pi (module docstring)."""
    return 2.0 * drag_coefficient / math.pi


def apply_water_model(
    model: mujoco.MjModel, water: WaterModel, geom_names: Sequence[str] = mjcf.LINK_NAMES
) -> None:
    """Write the water model into a compiled model's ellipsoid fluid coefficients of the hull
    cylinders (the USM's nine by default): the blunt drag from C_D (every drag and lift
    coefficient and the viscosity zero without drag and lift) and the virtual mass and inertia
    from strip theory (zero without added mass), each in the geom frame with z along the link."""
    geoms = [model.geom(name).id for name in geom_names]
    model.geom_fluid[geoms, 1 + _BLUNT] = blunt_coefficient(water.drag_coefficient)
    if not water.drag_and_lift:
        model.geom_fluid[geoms, DRAG_AND_LIFT_COEFFICIENTS] = 0.0
        model.opt.viscosity = 0.0
    virtual = np.zeros((len(geoms), 6))
    if water.added_mass and model.opt.density > 0.0:
        # per unit density, as MuJoCo stores it
        mass, inertia = link_added_inertia(model, water.added_mass_coefficient, 1.0, geom_names)
        virtual[:, [0, 1]] = mass[:, None]
        virtual[:, [3, 4]] = inertia[:, None]
    model.geom_fluid[geoms, FLUID_VIRTUAL_INERTIA] = virtual


class AddedMass:
    """M_A(q) of the USM's links and its implicit application to a MuJoCo step.

    For link i with geom frame axes (e_x, e_y, e_z = the link's axis) at its centre c_i, the
    rows of J_i that the added mass weighs are the lateral velocities e_x . v(c_i), e_y . v(c_i)
    and the angular rates e_x . omega_i, e_y . omega_i. Each is a row of MuJoCo's ``cdof``
    (com-based motion (omega, v) of every dof) dotted with a fixed 6-vector, masked to the dofs
    that move link i; the same rows of ``cdof_dot`` give J_dot qvel.

    Args:
        model: a compiled USM model (the plant's or a design model).
        coefficient: C_a.
        density: rho [kg/m^3].
        geom_names: the cylinder geoms that entrain water, one per link (the USM's by default).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        coefficient: float,
        density: float,
        geom_names: Sequence[str] = mjcf.LINK_NAMES,
    ) -> None:
        self.model = model
        self._geoms = np.array([model.geom(name).id for name in geom_names])
        bodies = model.geom_bodyid[self._geoms]
        mass, inertia = link_added_inertia(model, coefficient, density, geom_names)
        self.masses, self.inertias = mass, inertia
        self._weights = np.stack([mass, mass, inertia, inertia], axis=1)  # (9, 4)
        self._bias_weights = np.sqrt(self._weights)
        self._bodies = bodies
        self._root = int(model.body_rootid[bodies[0]])
        self._link_parent, self._dof_link = _link_tree(model, bodies)
        self._moves = _moved_links(self._link_parent)[:, self._dof_link]  # (9, nv): dof moves link
        self._row_weights = (self._bias_weights[:, :, None] * self._moves[:, None, :]).reshape(
            -1, model.nv
        )
        self._stored = _stored_entries(model)
        self._entry_of = _entry_indices(model, self._stored)
        self._rows = np.zeros((len(bodies), 4, 6))
        self._nominal = (mass, inertia, self._weights.copy())

    def scale(self, factor: float) -> None:
        """M_A times ``factor`` from the C_a it was built with (a plant whose water differs
        from the design model's, :mod:`usm_gym.plant_mismatch`), in place: the compiled steps
        read these arrays."""
        mass, inertia, weights = self._nominal
        self.masses, self.inertias = mass * factor, inertia * factor
        self._weights[:] = weights * factor
        self._bias_weights[:] = np.sqrt(self._weights)
        self._row_weights[:] = (self._bias_weights[:, :, None]
                                * self._moves[:, None, :]).reshape(-1, self.model.nv)

    def weighted_rows(self, data: mujoco.MjData) -> np.ndarray:
        """sqrt(M_A,i) J_i stacked over links, shape (36, nv); needs ``cdof`` and geom poses
        (``mj_kinematics`` and ``mj_comPos``)."""
        return self._weighted_rows(self._directions(data), data)

    def matrix(self, data: mujoco.MjData) -> np.ndarray:
        """M_A(q) = sum_i J_i^T M_A,i J_i in MuJoCo's generalized coordinates, (nv, nv)."""
        rows = self.weighted_rows(data)
        return rows.T @ rows

    def apply(self, data: mujoco.MjData) -> None:
        """Between ``mj_step1`` and ``mj_step2``: add M_A(q) into ``data.M`` and refactor, and add
        the fluid's share of the acceleration bias, -sum_i J_i^T M_A,i (J_dot_i qvel +
        omega_i x v_current), to ``qfrc_passive``. The current term makes the acceleration
        relative to the (constant) water velocity."""
        directions = self._directions(data)
        rows = self._weighted_rows(directions, data)
        # each link's acceleration at zero qacc, sum over the dofs that move it of cdof_dot qvel
        link_bias = self._moves @ (data.cdof_dot * data.qvel[:, None])  # (9, 6)
        bias = (directions @ link_bias[:, :, None])[:, :, 0]  # (9, 4)
        wind = self.model.opt.wind
        if wind.any():
            omega = data.cvel[self._bodies, :3]
            bias[:, :2] += (directions[:, :2, 3:] @ cross(omega, wind)[:, :, None])[:, :, 0]
        bias *= self._bias_weights
        data.M += (rows.T @ rows).ravel()[self._stored]
        mujoco.mj_factorM(self.model, data)
        data.qfrc_passive -= rows.T @ bias.ravel()

    def compiled_steps(self, data: mujoco.MjData) -> Callable[[int], None]:
        """A function ``steps(n)`` that advances ``data`` by n physics steps, each ``added mass
        (:meth:`apply`); mj_step2; mj_step1``, in one compiled call.

        The compiled added mass computes M_A(q) the way MuJoCo's composite-rigid-body algorithm
        computes M (Featherstone 2008, "Rigid Body Dynamics Algorithms", section 6.2): each
        link's spatial added inertia S_i = G_i^T diag(m_A, m_A, I_A, I_A) G_i in the com-based
        frame of ``cdof`` (G_i: the (4, 6) rows of :meth:`_directions`), summed from the tips
        to the base into composites S^c, and M_A[a, b] = cdof_a . S^c_body(a) cdof_b for every
        dof b on the path from dof a to the root; the bias forces are composed the same way.
        The loop calls MuJoCo's C functions (:mod:`usm_gym.mujoco_c`), so ten physics steps
        cross from Python once; where that library is not found the same compiled added mass
        runs from a Python loop. ``tests/test_water.py`` holds both equal to :meth:`apply`.
        """
        model = self.model
        arrays = self.kernel_arguments(data, data.M, data.qfrc_passive)
        functions = mujoco_c.c_functions()
        if functions is None:

            def steps(n: int) -> None:
                for _ in range(n):
                    composite_added_mass(*arrays)
                    mujoco.mj_factorM(model, data)
                    mujoco.mj_step2(model, data)
                    mujoco.mj_step1(model, data)

            return steps
        addresses = (model._address, data._address)

        def compiled_steps(n: int) -> None:
            _added_mass_steps(n, functions.factorM, functions.step2, functions.step1,
                              *addresses, *arrays)

        compiled_steps.keep = (model, data)  # the addresses stay valid while this lives
        return compiled_steps

    def kernel_arguments(
        self, data: mujoco.MjData, mass_matrix: np.ndarray, qfrc_passive: np.ndarray
    ) -> tuple:
        """The arguments of the compiled added mass (:meth:`compiled_steps`) on ``data``, adding
        into ``mass_matrix`` (laid out as ``data.M``) and ``qfrc_passive``: views into MjData's
        buffers, so they stay current, for compiled code that calls the kernel itself."""
        return (
            data.geom_xmat, data.geom_xpos, data.subtree_com[self._root], data.cdof,
            data.cdof_dot, data.qvel, data.cvel, self.model.opt.wind, self._geoms, self._bodies,
            self._weights, self._link_parent, self._dof_link, self.model.dof_parentid,
            self._entry_of, mass_matrix, qfrc_passive,
        )

    def _weighted_rows(self, directions: np.ndarray, data: mujoco.MjData) -> np.ndarray:
        return (directions.reshape(-1, 6) @ data.cdof.T) * self._row_weights

    def _directions(self, data: mujoco.MjData) -> np.ndarray:
        """(9, 4, 6) row vectors g with J_i row = g . cdof: lateral velocity at the centre
        ((c_i - c) x e, e) for e = e_x, e_y, then angular rate (e, 0)."""
        axes = data.geom_xmat[self._geoms].reshape(-1, 3, 3)[:, :, :2]  # columns e_x, e_y
        skews = skew(data.geom_xpos[self._geoms] - data.subtree_com[self._root])
        lateral = axes.transpose(0, 2, 1)
        rows = self._rows
        rows[:, :2, :3] = (skews @ axes).transpose(0, 2, 1)
        rows[:, :2, 3:] = lateral
        rows[:, 2:, :3] = lateral
        return rows


@numba.njit(cache=True)
def _added_mass_steps(
    n, factor_m, step2, step1, model_address, data_address, *arrays
):  # pragma: no cover - compiled; AddedMass.apply is the reference it is tested against
    """n physics steps: the added mass, ``mj_factorM``, ``mj_step2``, ``mj_step1`` (the last
    three by their addresses)."""
    for _ in range(n):
        composite_added_mass(*arrays)
        mujoco_c.call_model_data(factor_m, model_address, data_address)
        mujoco_c.call_model_data(step2, model_address, data_address)
        mujoco_c.call_model_data(step1, model_address, data_address)


@numba.njit(cache=True)
def composite_added_mass(
    geom_xmat, geom_xpos, com, cdof, cdof_dot, qvel, cvel, wind, geoms, bodies, weights,
    link_parent, dof_link, dof_parentid, entry_of, mass_matrix, qfrc_passive,
):  # pragma: no cover - compiled; AddedMass.apply is the reference it is tested against
    """M_A into ``mass_matrix`` and the bias into ``qfrc_passive`` by composite inertias (see
    :meth:`AddedMass.compiled_steps`), without the refactorization. Links are ordered parent
    first; ``link_parent`` is -1 at the root; every dof sits on a link (``dof_link``);
    ``entry_of[i * nv + j]`` is the index of M[i, j] in MuJoCo's sparse ``mass_matrix``."""
    n_links, nv = geoms.shape[0], cdof.shape[0]
    inertia = np.zeros((n_links, 6, 6))  # upper triangles until the composites are summed
    force = np.zeros((n_links, 6))
    acceleration = np.zeros((n_links, 6))  # each link's acceleration at zero qacc
    for j in range(nv):
        for c in range(6):
            acceleration[dof_link[j], c] += cdof_dot[j, c] * qvel[j]
    for link in range(n_links):
        parent = link_parent[link]
        if parent >= 0:
            for c in range(6):
                acceleration[link, c] += acceleration[parent, c]
    g = np.zeros(6)
    for link in range(n_links):
        geom, body = geoms[link], bodies[link]
        r0, r1, r2 = (geom_xpos[geom, 0] - com[0], geom_xpos[geom, 1] - com[1],
                      geom_xpos[geom, 2] - com[2])
        w0, w1, w2 = cvel[body, 0], cvel[body, 1], cvel[body, 2]
        current = (w1 * wind[2] - w2 * wind[1], w2 * wind[0] - w0 * wind[2],
                   w0 * wind[1] - w1 * wind[0])  # omega x v_current
        S, F, A = inertia[link], force[link], acceleration[link]
        for k in range(2):  # geom axes x and y: the link's lateral directions
            e0, e1, e2 = geom_xmat[geom, k], geom_xmat[geom, 3 + k], geom_xmat[geom, 6 + k]
            # the lateral velocity at the centre, g = ((c_i - c) x e, e) . cdof
            g[0], g[1], g[2] = r1 * e2 - r2 * e1, r2 * e0 - r0 * e2, r0 * e1 - r1 * e0
            g[3], g[4], g[5] = e0, e1, e2
            m = weights[link, k]
            value = m * (g[0] * A[0] + g[1] * A[1] + g[2] * A[2] + e0 * (A[3] + current[0])
                         + e1 * (A[4] + current[1]) + e2 * (A[5] + current[2]))
            for a in range(6):
                F[a] += g[a] * value
                for c in range(a, 6):
                    S[a, c] += m * g[a] * g[c]
            # the angular rate about e, g = (e, 0) . cdof
            m = weights[link, 2 + k]
            value = m * (e0 * A[0] + e1 * A[1] + e2 * A[2])
            for a in range(3):
                F[a] += g[3 + a] * value
                for c in range(a, 3):
                    S[a, c] += m * g[3 + a] * g[3 + c]
    for link in range(n_links - 1, 0, -1):  # composites: children into parents
        parent = link_parent[link]
        if parent >= 0:
            for a in range(6):
                force[parent, a] += force[link, a]
                for c in range(a, 6):
                    inertia[parent, a, c] += inertia[link, a, c]
    for link in range(n_links):
        for a in range(6):
            for c in range(a):
                inertia[link, a, c] = inertia[link, c, a]
    column = np.zeros(6)
    for i in range(nv):
        link = dof_link[i]
        value = 0.0
        for a in range(6):
            s = 0.0
            for c in range(6):
                s += inertia[link, a, c] * cdof[i, c]
            column[a] = s
            value += cdof[i, a] * force[link, a]
        qfrc_passive[i] -= value
        j = i
        while j >= 0:  # dof i and its ancestors: the stored entries of row i
            s = 0.0
            for a in range(6):
                s += cdof[j, a] * column[a]
            mass_matrix[entry_of[i * nv + j]] += s
            j = dof_parentid[j]


def _moved_links(link_parent: np.ndarray) -> np.ndarray:
    """(n, n) 1 where link j is link i or one of its ancestors, so that j's dofs move link i."""
    moved = np.eye(len(link_parent))
    for link, parent in enumerate(link_parent):  # parents come first
        if parent >= 0:
            moved[link] += moved[parent]
    return moved


def _link_tree(model: mujoco.MjModel, bodies: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each link's parent link (-1 at the root) and each dof's link, checked to be what the
    composite recursion needs (links parent first, dofs on links)."""
    index = {int(body): link for link, body in enumerate(bodies)}
    parents = np.full(len(bodies), -1, dtype=np.int64)
    for link, body in enumerate(bodies):
        body = int(model.body_parentid[body])
        while body > 0 and body not in index:
            body = int(model.body_parentid[body])
        parents[link] = index.get(body, -1)
    dof_link = np.array([index.get(int(body), -1) for body in model.dof_bodyid], dtype=np.int64)
    if np.any(parents >= np.arange(len(bodies))) or np.any(dof_link < 0):
        raise ValueError("the added mass needs its links parent first and every dof on a link")
    return parents, dof_link


def _entry_indices(model: mujoco.MjModel, stored: np.ndarray) -> np.ndarray:
    """For the compiled added mass: the index in ``data.M`` of M[i, j] at i * nv + j, checked
    to exist for every dof j on the path from dof i to the root (what the kernel writes)."""
    entry_of = np.full(model.nv * model.nv, -1, dtype=np.int64)
    entry_of[stored] = np.arange(len(stored))
    for i in range(model.nv):
        j = i
        while j >= 0:
            if entry_of[i * model.nv + j] < 0:
                body = model.body(model.dof_bodyid[i]).name
                raise ValueError(
                    f"MuJoCo stores the mass matrix of body {body!r} as a diagonal (a 'simple' "
                    "body), which cannot hold the couplings of its added mass; a rotated "
                    "inertial frame (quat) or a child body makes MuJoCo store it in full"
                )
            j = int(model.dof_parentid[j])
    return entry_of


def _stored_entries(model: mujoco.MjModel) -> np.ndarray:
    """For each entry of ``data.M`` (MuJoCo's sparse lower triangle), its index in the
    row-major dense (nv, nv) matrix."""
    probe = mujoco.MjData(model)
    probe.M[:] = np.arange(1, len(probe.M) + 1)
    dense = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, probe, dense)
    rows, cols = np.tril_indices(model.nv)
    order = dense[rows, cols].astype(np.int64) - 1
    stored = order >= 0
    flat = np.full(len(probe.M), -1, dtype=np.int64)
    flat[order[stored]] = rows[stored] * model.nv + cols[stored]
    if np.any(flat < 0):
        raise ValueError("unexpected layout of MuJoCo's sparse mass matrix")
    return flat
