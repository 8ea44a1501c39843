"""The contract of the compiled path, in one place and without numba.

The two numba kernels (:mod:`opfric.control._kernel` for the control step,
:mod:`opfric.sim._kernel` for the plant) and the classes that feed them (tasks, friction
models and compensations, through their ``kernel_spec()``) agree on what is here, and
only here:

- the kinds, as :class:`~enum.IntEnum`: :class:`TaskKind`, :class:`CompensationKind`,
  :class:`FrictionKind`; a ``kernel_spec()`` returns one of the named tuples
  :class:`TaskSpec`, :class:`CompensationSpec`, :class:`FrictionSpec`;
- the layout of the parameters: the control step's one parameter array, its fields in
  order (:class:`ControlParam`) and where each starts (:func:`control_param_start`, a
  plain function the kernel compiles too), filled by :func:`pack_control_parameters`;
  the plant's parameters are rows of its one work array (:class:`PlantRow`, filled by
  :func:`pack_plant_parameters`);
- the rows of the control step's results and scratch (:class:`StepRow`,
  :class:`StepMatrix`, :func:`step_matrix_start`, :class:`StepInt`) and of the plant's
  work array (:class:`PlantRow`);
- the series limit :data:`SERIES_LIMIT` and the scalar exact update
  :func:`relax_scalar` (``x+ = exp(-a h) x + phi b``), which both kernels compile and
  which :func:`opfric.friction.base.relax` vectorises;
- the backend choice (:data:`BACKENDS`, :func:`choose_backend`) of the controller and
  the plant.

The functions here that a kernel compiles (``relax_scalar``, ``*_start``) use only
scalars and the enums: numba compiles them as they are, and the NumPy path calls the
same code.
"""

from __future__ import annotations

import importlib.util
import math
from enum import IntEnum
from functools import cache
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from .exceptions import ChoiceError, InvalidInputError, MissingDependencyError

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

__all__ = [
    "BACKENDS",
    "REPRESENTATION_SINGULAR",
    "RPY_PITCH",
    "SERIES_LIMIT",
    "CompensationKind",
    "CompensationSpec",
    "ControlParam",
    "FrictionKind",
    "FrictionSpec",
    "PlantRow",
    "StepInt",
    "StepMatrix",
    "StepRow",
    "TaskKind",
    "TaskSpec",
    "choose_backend",
    "control_param_start",
    "pack_control_parameters",
    "pack_plant_parameters",
    "relax_scalar",
    "step_int_start",
    "step_matrix_start",
    "step_work_rows",
]

#: Below this value of ``a h``, ``(1 - exp(-a h)) / (a h)`` is replaced by ``1 - a h / 2``:
#: the neglected term, ``(a h)^2 / 6 < 2e-25``, is far below the float64 resolution.
SERIES_LIMIT = 1e-12


def relax_scalar(z: float, a: float, b: float, h: float) -> float:
    """Exact solution after ``h`` of ``dz/dt = -a z + b``, ``a >= 0`` and ``b`` held.

        z(h) = exp(-a h) z + phi b,    phi = (1 - exp(-a h)) / a   (-> h as a -> 0)

    The update of docs/theory.md, "Discrete time", for the plant's bristle state (2) and
    the observer (8)-(9): ``phi`` from ``expm1`` (no cancellation for small ``a h``) and
    by its series below :data:`SERIES_LIMIT`, so that ``a = 0`` needs no special case.
    Both kernels compile this function; :func:`opfric.friction.base.relax` is its
    vectorised form (their agreement is tested).

    Args:
        z: The state at the start.
        a: The decay rate ``a >= 0`` [1/s].
        b: The constant input [state unit / s].
        h: The time step ``h >= 0`` [s].

    Returns:
        The state after ``h``.
    """
    neg_ah = -a * h
    phi_over_h = math.expm1(neg_ah) / neg_ah if neg_ah < -SERIES_LIMIT else 1.0 + 0.5 * neg_ah
    return math.exp(neg_ah) * z + (h * phi_over_h) * b


# --- kinds --------------------------------------------------------------------------------


class TaskKind(IntEnum):
    """The task outputs the compiled control step computes."""

    POSITION = 0  #: tip position along chosen world axes (:class:`~opfric.PositionTask`)
    POSE_RPY = 1  #: position + roll-pitch-yaw (:class:`~opfric.PoseTask`, ``"rpy"``)


class CompensationKind(IntEnum):
    """The friction terms the compiled control step adds."""

    NONE = 0  #: no friction term
    VISCOUS = 1  #: ``Fv qd`` (18)
    COULOMB = 2  #: ``Fv qd + Fc sign(qd)`` (17)
    DAHL_EXACT = 3  #: ``Fv qd + Sigma0 zhat`` (7), observer (8)-(9), exact update
    DAHL_EULER = 4  #: the same observer by forward Euler


class FrictionKind(IntEnum):
    """The plant friction models the compiled plant step integrates."""

    VISCOUS = 0  #: ``f = Fv v``
    COULOMB = 1  #: ``f = Fv v + Fc sign(v)``
    DAHL = 2  #: ``f = Sigma0 z + Fv v``, ``dz/dt = -Psi(v) z + v`` (2)-(3)


#: index of the pitch in the output ``(x, y, z, roll, pitch, yaw)`` of a pose task
RPY_PITCH = 4
#: what the control step returns when ``|cos(pitch)|`` is below the task's limit
REPRESENTATION_SINGULAR = -1.0

_EMPTY: FloatArray = np.zeros(0)
_EMPTY.setflags(write=False)


class TaskSpec(NamedTuple):
    """What the compiled control step needs of a task.

    Attributes:
        kind: which output the kernel computes.
        rows: the world axes (0, 1, 2 for x, y, z) of a position task, int64; empty for
            a pose task.
        min_cos_pitch: a pose task refuses ``|cos(pitch)|`` below this (its
            representation singularity); 0 for a position task.
    """

    kind: TaskKind
    rows: IntArray
    min_cos_pitch: float = 0.0


class CompensationSpec(NamedTuple):
    """What the compiled control step needs of a compensation.

    Attributes:
        kind: which friction term the kernel adds.
        fv, fc, sigma0, k0, psi_per_speed: its parameters, shape (n,); the ones it does
            not use are empty.
        state: the live state of an observer, rows ``x`` and ``v_last`` (shape (2, n)),
            updated in place by the kernel; ``None`` for a static law.
    """

    kind: CompensationKind
    fv: FloatArray = _EMPTY
    fc: FloatArray = _EMPTY
    sigma0: FloatArray = _EMPTY
    k0: FloatArray = _EMPTY
    psi_per_speed: FloatArray = _EMPTY
    state: FloatArray | None = None


class FrictionSpec(NamedTuple):
    """What the compiled plant step needs of a friction model.

    Attributes:
        kind: which model the kernel integrates.
        fv, fc, sigma0, psi_per_speed: its parameters, shape (n,); the ones it does not
            use are empty (``psi_per_speed = sigma0 / fc`` for Dahl).
    """

    kind: FrictionKind
    fv: FloatArray = _EMPTY
    fc: FloatArray = _EMPTY
    sigma0: FloatArray = _EMPTY
    psi_per_speed: FloatArray = _EMPTY


# --- the control step's parameters, results and scratch ----------------------------------


class ControlParam(IntEnum):
    """Fields of the control step's parameter array, in order (sizes: see
    :func:`control_param_start`)."""

    Y_D = 0  #: target output (n,)
    KP = 1  #: Kp, row-major (n * n,)
    KV = 2  #: Kv, row-major (n * n,)
    FV = 3  #: (n,) [N m s/rad]
    FC = 4  #: (n,) [N m]
    SIGMA0 = 5  #: (n,) [N m/rad]
    K0 = 6  #: (n,) [s rad/(kg m^2)]
    PSI_PER_SPEED = 7  #: sigma0 / fc (n,) [1/rad]
    DT = 8  #: sample period [s], one number
    MIN_COS_PITCH = 9  #: see :class:`TaskSpec`, one number
    END = 10  #: the array's length starts here


def control_param_start(field: int, n: int) -> int:
    """Index where ``field`` (a :class:`ControlParam`) starts, for ``n`` joints.

    ``KP`` and ``KV`` hold ``n * n`` numbers, ``DT`` and ``MIN_COS_PITCH`` one, the others
    ``n``; ``control_param_start(ControlParam.END, n)`` is the array's length.
    """
    start = 0
    for f in range(field):
        if f == ControlParam.KP or f == ControlParam.KV:
            start += n * n
        elif f >= ControlParam.DT:
            start += 1
        else:
            start += n
    return start


class StepRow(IntEnum):
    """Rows of the control step's (rows, n) results array; the first five are results."""

    TAU = 0  #: torque [N m]
    U = 1  #: resolved joint acceleration [rad/s^2]
    Y = 2  #: output y = h(q)
    ERROR = 3  #: y_d - y, angles wrapped
    Z_HAT = 4  #: the friction state estimate the torque used [rad]
    JDV = 5  #: scratch: Jdot v
    RHS = 6  #: scratch: Kp e - Kv J v - Jdot v
    JV = 7  #: scratch: J v
    COLUMN = 8  #: scratch: a column of a solve
    COUNT = 9  #: number of rows


class StepMatrix(IntEnum):
    """The (n, n) matrices below the rows in the control step's (rows, n) work array."""

    JACOBIAN = 0  #: the analytical Jacobian J of (6)
    LU = 1  #: LU factors of J
    LU_GEOMETRIC = 2  #: LU factors of the geometric Jacobian (pose task)
    COUNT = 3  #: number of matrices


def step_matrix_start(matrix: int, n: int) -> int:
    """The work array's row where ``matrix`` (a :class:`StepMatrix`) starts: its rows are
    ``[start, start + n)`` (slices, no reshape: numba's reshape costs 70 ns a call)."""
    return StepRow.COUNT + matrix * n


def step_work_rows(n: int) -> int:
    """Rows of the control step's (rows, n) work array: the results, then the matrices."""
    return int(step_matrix_start(StepMatrix.COUNT, n))


class StepInt(IntEnum):
    """Fields of the control step's int64 array (sizes: see :func:`step_int_start`)."""

    TASK_KIND = 0  #: a :class:`TaskKind`, one number
    COMPENSATION_KIND = 1  #: a :class:`CompensationKind`, one number
    ROWS = 2  #: the world axes of a position task (n,)
    PIVOTS = 3  #: the LU pivots (n,)
    END = 4  #: the array's length starts here


def step_int_start(field: int, n: int) -> int:
    """Index where ``field`` (a :class:`StepInt`) starts, for ``n`` joints.

    ``ROWS`` and ``PIVOTS`` hold ``n`` numbers, the kinds one each.
    """
    start = 0
    for f in range(field):
        if f == StepInt.ROWS or f == StepInt.PIVOTS:
            start += n
        else:
            start += 1
    return start


def pack_control_parameters(
    y_d: FloatArray,
    kp: FloatArray,
    kv: FloatArray,
    compensation: CompensationSpec,
    dt: float,
    min_cos_pitch: float,
) -> FloatArray:
    """The control step's parameter array (:class:`ControlParam`); unused fields are 0."""
    n = y_d.shape[0]
    params = np.zeros(control_param_start(ControlParam.END, n))
    fields: dict[int, FloatArray | float] = {
        ControlParam.Y_D: y_d,
        ControlParam.KP: kp.ravel(),
        ControlParam.KV: kv.ravel(),
        ControlParam.FV: compensation.fv,
        ControlParam.FC: compensation.fc,
        ControlParam.SIGMA0: compensation.sigma0,
        ControlParam.K0: compensation.k0,
        ControlParam.PSI_PER_SPEED: compensation.psi_per_speed,
        ControlParam.DT: dt,
        ControlParam.MIN_COS_PITCH: min_cos_pitch,
    }
    for field, value in fields.items():
        values = np.atleast_1d(np.asarray(value, dtype=np.float64))
        if values.size:
            start = control_param_start(field, n)
            params[start : start + values.size] = values
    return params


# --- the plant's work array: parameters and state ----------------------------------------


class PlantRow(IntEnum):
    """Rows of the plant's one (rows, nq) array: the friction parameters, then the state
    and scratch of a step (a velocity-sized row uses its first ``nv`` entries)."""

    FV = 0  #: viscous coefficients [N m s/rad]
    FC = 1  #: Coulomb levels [N m]
    SIGMA0 = 2  #: bristle stiffnesses [N m/rad]
    PSI_PER_SPEED = 3  #: sigma0 / fc [1/rad]
    Q = 4  #: configuration (nq,)
    V = 5  #: joint velocity [rad/s]
    Z = 6  #: friction state (its first ``state_dim`` entries)
    TAU = 7  #: the held torque [N m]
    NET = 8  #: tau - f(z, v), the torque given to ABA [N m]
    Q_MID = 9  #: the midpoint configuration (nq,)
    V_MID = 10  #: the midpoint velocity [rad/s]
    COUNT = 11  #: number of rows


def pack_plant_parameters(spec: FrictionSpec, work: FloatArray) -> None:
    """Write the friction parameters into their rows of the plant's ``work`` array (the
    ones ``spec`` leaves empty are 0)."""
    fields = {
        PlantRow.FV: spec.fv,
        PlantRow.FC: spec.fc,
        PlantRow.SIGMA0: spec.sigma0,
        PlantRow.PSI_PER_SPEED: spec.psi_per_speed,
    }
    for row, values in fields.items():
        work[row] = 0.0
        work[row, : values.size] = values


# --- the backend ------------------------------------------------------------------------

#: the arithmetic after the Pinocchio calls: compiled when possible, compiled, or NumPy
BACKENDS = ("auto", "numba", "numpy")


@cache
def numba_installed() -> bool:
    """Whether numba can be imported (without importing it)."""
    return importlib.util.find_spec("numba") is not None


def choose_backend(requested: str, *, known: bool, subject: str) -> str:
    """``"numba"`` or ``"numpy"`` for a controller or a plant.

    Args:
        requested: one of :data:`BACKENDS`; ``"auto"`` takes numba when it is installed
            and its kernel knows the maths (``known``).
        known: whether every part has a ``kernel_spec()`` (a subclass that redefines the
            maths has none).
        subject: what is being set up, for the messages.

    Raises:
        ChoiceError: ``requested`` is not one of :data:`BACKENDS`.
        MissingDependencyError: ``"numba"`` without numba installed.
        InvalidInputError: ``"numba"`` for parts its kernel does not know.
    """
    if not isinstance(requested, str) or requested not in BACKENDS:
        raise ChoiceError("backend", requested, BACKENDS)
    if requested == "numpy":
        return "numpy"
    if not numba_installed():
        if requested == "numba":
            raise MissingDependencyError(
                "numba", "backend='numba'", "pip install numba (or use backend='numpy')"
            )
        return "numpy"
    if not known:
        if requested == "numba":
            raise InvalidInputError(
                f"backend 'numba' does not know {subject}; use backend='numpy' (or 'auto')"
            )
        return "numpy"
    return "numba"
