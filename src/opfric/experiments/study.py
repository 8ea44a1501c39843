"""A robustness study: every law on many plants whose friction is not the controllers' model.

The paper assumes the friction parameters known exactly. A study draws, for each run, the
plant's Dahl parameters around the controllers' nominal ones, each of ``sigma0``, ``fc``
and ``fv`` of each joint scaled by ``exp(spread * N(0, 1))``, and runs every law on that
plant from the scenario's start to its target. The controllers keep the nominal values:
(18) and (17) their ``Fv`` and ``Fc``, the observer its ``Sigma0``, ``fc`` and ``fv``. The
result is one row per (run, law): the factors, the steady-state error, the ripple, whether
the run settled, the fraction of samples with a clipped torque, and the status.

Where it runs does not change it. All the factors are drawn up front, in the client, with
one generator seeded by ``seed`` over an array of shape (runs, 3, nv) (so the first runs
of a longer study are the runs of a shorter one); a task gets its factors as numbers, and
a worker rebuilds the scenario from the small :class:`StudySpec` (once per process), never
from a pickled Pinocchio model. The same spec gives the same rows on one worker, on many,
or on a cluster of other machines running the same versions.

What theory says. The static laws (18), (17) and the plain law add no torque at rest, so
presliding friction holds them wherever ``Kp ytilde = J M^-1 Sigma0 z`` balances, whatever
the parameters. The observer's state obeys ``dx/dt = K0 u - Psi zhat + qd``: at rest
(``qd = 0``, ``Psi = 0``) it integrates ``K0 u = K0 J^-1 Kp ytilde``, so the only point where
the arm and the observer can both rest is ``ytilde = 0``, with or without a mismatch. A
mismatch does not stop the Dahl law at a wrong pose; it slows its approach
(``tests/test_study.py`` checks both).
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import hashlib
import json
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from .. import __version__
from .._urdf import MAX_JOINTS
from .._validation import FloatArray, integer, positive_scalar, real_array
from ..control.registry import compensation_label
from ..exceptions import (
    ChoiceError,
    GainError,
    InvalidInputError,
    NonFiniteError,
    OpfricError,
    OpfricWarning,
    ShapeError,
    SimulationError,
    SimulationInterruptedError,
    StudyFileError,
    WrongTypeError,
)
from ..friction import DahlFriction, FrictionModel
from ..robot import load_robot
from .scenario import SENSORS, Scenario, build_scenario
from .study_report import StudySummary, format_study, study_figure, summarise
from .study_results import ResultsFile

if TYPE_CHECKING:
    from distributed import Client

__all__ = [
    "DEFAULT_LAWS",
    "FACTOR_KINDS",
    "StudyProgress",
    "StudyResult",
    "StudyRow",
    "StudySpec",
    "StudySummary",
    "draw_scales",
    "format_study",
    "mismatched_plant",
    "run_study",
    "simulate_one",
    "study_figure",
    "study_scenario",
    "summarise",
]

#: the laws a study compares unless told otherwise: the plain law, (18), (17), (7)-(9)
DEFAULT_LAWS = ("none", "viscous", "coulomb", "dahl")
#: the plant parameters a study scales, in the order of the factors' rows
FACTOR_KINDS = ("sigma0", "fc", "fv")
#: the version of the results' layout (a file of another version is not resumed)
RESULTS_FORMAT = 1
#: the trailing window of the steady-state numbers [s]
WINDOW = 1.0

Matrix = tuple[tuple[float, ...], ...]
GainValue = float | tuple[float, ...] | Matrix


def _frozen(name: str, value: ArrayLike) -> GainValue:
    """``value`` as a float, a tuple or a tuple of tuples (hashable, JSON-able, finite)."""
    try:
        arr = real_array(name, value, "numbers: a scalar, a vector or a matrix")
    except NonFiniteError:  # an integer past float's range
        raise GainError(name, value, "finite") from None
    if arr.ndim > 2 or arr.size == 0:
        raise ShapeError(name, arr.shape, "a scalar, a vector or a matrix")
    if not np.all(np.isfinite(arr)):
        raise GainError(name, arr.tolist(), "finite")
    if arr.ndim == 0:
        return float(arr)
    if arr.ndim == 1:
        return tuple(float(v) for v in arr)
    return tuple(tuple(float(v) for v in row) for row in arr)


def _friction_triple(
    value: Any,
) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]] | None:
    """``StudySpec.friction`` checked: ``None``, or ``(sigma0, fc, fv)`` that make a
    :class:`~opfric.DahlFriction` (one value per joint each)."""
    if value is None:
        return None
    if not isinstance(value, tuple | list) or len(value) != len(FACTOR_KINDS):
        raise WrongTypeError(
            "friction", value, "(sigma0, fc, fv) tuple, one value per joint each, or None"
        )
    try:
        model = DahlFriction(*value)
    except OpfricError as exc:
        raise InvalidInputError(f"friction {value!r} is not a Dahl model: {exc}") from None
    return (
        tuple(map(float, model.sigma0)),
        tuple(map(float, model.fc)),
        tuple(map(float, model.fv)),
    )


@dataclass(frozen=True)
class StudyGains:
    """The controllers' gains of a study (``None``: the arm's data file, else the design of
    :func:`~opfric.experiments.scenario.build_scenario`).

    Attributes:
        kp: Kp [1/s^2]: a scalar, a diagonal or a matrix.
        kv: Kv [1/s]: a scalar, a diagonal or a matrix.
        k0: the observer gain K0 [s], a scalar or one per joint.
        dt: the sample period [s].

    Raises:
        ShapeError, GainError: a gain that is not a finite scalar, vector or matrix of
            numbers; ``dt`` not a positive number.
    """

    kp: GainValue | None = None
    kv: GainValue | None = None
    k0: GainValue | None = None
    dt: float | None = None

    def __post_init__(self) -> None:
        for name in ("kp", "kv", "k0"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, _frozen(name, value))
        if self.dt is not None:
            object.__setattr__(self, "dt", positive_scalar("dt", self.dt))


@dataclass(frozen=True)
class StudySpec:
    """What a study runs, as small picklable data (a worker rebuilds the scenario from it).

    Attributes:
        robot: a robot name (bundled or example-robot-data) or a URDF path (the same path
            must hold the same file on every machine of a cluster).
        tip: the end-effector frame (default: the data file's, else the last frame).
        locks: joints removed from the model, ``(name, position or None)`` pairs.
        friction: the controllers' nominal Dahl model as ``(sigma0, fc, fv)`` per joint
            (``None``: the arm's data file, else the documented defaults); see
            :meth:`with_friction`.
        gains: the controllers' gains; see :meth:`with_gains`.
        compensations: the laws, names of :data:`opfric.control.registry.COMPENSATIONS`.
        spread: the standard deviation of the log of every factor (0.3: about +-30 %), or
            one per parameter and joint, shape (3, nv) in the order of :data:`FACTOR_KINDS`
            (see :meth:`with_friction` for spreads from standard errors).
        runs: how many plants to draw.
        seed: the seed of the draws (a non-negative integer).
        duration: simulated time per run [s] (default: the scenario's).
        sensor: ``"ideal"`` or ``"encoder"``.

    Raises:
        InvalidInputError: a value of the wrong type or out of range (the message names
            it); ``ChoiceError`` for an unknown law or sensor.
    """

    robot: str = "pelican"
    tip: str | None = None
    locks: tuple[tuple[str, float | None], ...] = ()
    friction: tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]] | None = None
    gains: StudyGains = StudyGains()
    compensations: tuple[str, ...] = DEFAULT_LAWS
    spread: float | Matrix = 0.3
    runs: int = 20
    seed: int = 0
    duration: float | None = None
    sensor: str = "ideal"

    def __post_init__(self) -> None:
        if not isinstance(self.robot, str) or not self.robot:
            raise WrongTypeError("robot", self.robot, "robot name or URDF path (a str)")
        if self.tip is not None and not isinstance(self.tip, str):
            raise WrongTypeError("tip", self.tip, "frame name (a str)")
        try:
            locks = tuple((n, None if v is None else float(v)) for n, v in self.locks)
            named = all(isinstance(n, str) and n for n, _ in locks)
        except (TypeError, ValueError, OverflowError):
            named = False
        if not named:
            raise InvalidInputError(
                f"locks {self.locks!r}: expected (joint name, position or None) pairs"
            )
        object.__setattr__(self, "locks", locks)
        if isinstance(self.runs, bool) or not isinstance(self.runs, int) or self.runs < 1:
            raise GainError("runs", self.runs, "a positive integer")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise GainError("seed", self.seed, "a non-negative integer")
        spread = _frozen("spread", self.spread)
        if isinstance(spread, tuple) and (
            not isinstance(spread[0], tuple) or len(spread) != len(FACTOR_KINDS)
        ):
            raise ShapeError(
                "spread", np.shape(spread), "a scalar or (3, nv): sigma0, fc, fv per joint"
            )
        if np.any(np.asarray(spread) < 0):
            raise GainError("spread", self.spread, "non-negative")
        object.__setattr__(self, "spread", spread)
        object.__setattr__(self, "friction", _friction_triple(self.friction))
        if not isinstance(self.gains, StudyGains):
            raise WrongTypeError("gains", self.gains, "StudyGains (see StudySpec.with_gains)")
        if isinstance(self.compensations, str):
            object.__setattr__(self, "compensations", (self.compensations,))
        if not isinstance(self.compensations, tuple | list):
            raise WrongTypeError("compensations", self.compensations, "tuple of law names")
        laws = tuple(self.compensations)
        if not laws:
            raise InvalidInputError("compensations is empty; give at least one law, e.g. 'dahl'")
        for law in laws:
            compensation_label(law)  # ChoiceError naming the registry's laws
        if len(set(laws)) != len(laws):
            raise InvalidInputError(f"compensations {list(laws)} names a law twice")
        object.__setattr__(self, "compensations", laws)
        if not isinstance(self.sensor, str) or self.sensor not in SENSORS:
            raise ChoiceError("sensor", self.sensor, SENSORS)
        if self.duration is not None:
            object.__setattr__(self, "duration", positive_scalar("duration", self.duration))

    # --- the seams for friction and gains files ----------------------------------------

    def with_friction(
        self, model: FrictionModel, *, stderr: Mapping[str, ArrayLike] | None = None
    ) -> StudySpec:
        """This spec with ``model`` as the controllers' nominal friction.

        Args:
            model: a Dahl model, or any model with ``sigma0``, ``fc`` and ``fv`` (or
                ``sigma2``) parameters (an identified one, e.g. ``opfric.load_friction``).
            stderr: standard errors of the identification by parameter name (``sigma0``,
                ``fc``, ``fv``, or ``sigma2`` for ``fv``; (nv,) each), e.g. the
                ``stderr`` of :func:`opfric.identify.friction_file.load_friction_file`.
                When given, the spread of each factor is the relative standard error
                ``stderr / value`` of that parameter and joint: the log-normal factor has,
                to first order, the identification's spread. A ``nan`` entry (the fit gave
                no standard error: a parameter it could not identify) keeps this spec's
                spread for that parameter and joint.

        Raises:
            WrongTypeError: ``model`` is not a friction model, ``stderr`` not a mapping.
            InvalidInputError: the model lacks a parameter, or a standard error is missing,
                negative or of the wrong shape.
        """
        if not isinstance(model, FrictionModel):
            raise WrongTypeError("model", model, "friction model (e.g. opfric.load_friction)")
        if stderr is not None and not isinstance(stderr, Mapping):
            raise WrongTypeError("stderr", stderr, "mapping of parameter name -> errors")
        params = model.parameters
        values = []
        for kind in FACTOR_KINDS:
            key = "sigma2" if kind == "fv" and "fv" not in params else kind
            if key not in params:
                raise InvalidInputError(
                    f"a study needs {kind} of the controllers' friction model; {model!r} has "
                    f"only {sorted(params)}"
                )
            values.append(np.asarray(params[key], dtype=float))
        nominal = DahlFriction(*values)
        friction = (
            tuple(map(float, nominal.sigma0)),
            tuple(map(float, nominal.fc)),
            tuple(map(float, nominal.fv)),
        )
        spread: float | Matrix = self.spread
        if stderr is not None:
            shape = (len(FACTOR_KINDS), nominal.n_joints)
            if np.ndim(self.spread) and np.shape(self.spread) != shape:
                raise ShapeError("spread", np.shape(self.spread), f"a scalar or {shape}")
            before = np.broadcast_to(np.asarray(self.spread, dtype=float), shape)
            rel = []
            for k, (kind, value) in enumerate(zip(FACTOR_KINDS, values, strict=True)):
                key = "sigma2" if kind == "fv" and kind not in stderr else kind
                if key not in stderr:
                    raise InvalidInputError(
                        f"stderr has no {kind!r}; it needs {list(FACTOR_KINDS)}"
                    )
                se = _standard_errors(f"stderr of {kind}", stderr[key], value.size)
                with np.errstate(divide="ignore", invalid="ignore"):
                    relative = np.where(value > 0, se / value, 0.0)
                rel.append(np.where(np.isnan(se), before[k], relative))
            spread = tuple(tuple(float(v) for v in row) for row in rel)
        return dataclasses.replace(self, friction=friction, spread=spread)

    def with_gains(
        self,
        *,
        kp: ArrayLike | None = None,
        kv: ArrayLike | None = None,
        k0: ArrayLike | None = None,
        dt: float | None = None,
    ) -> StudySpec:
        """This spec with the controllers' gains (those not given: the arm's data file)."""
        gains = StudyGains(kp=kp, kv=kv, k0=k0, dt=dt)  # type: ignore[arg-type]  # frozen there
        return dataclasses.replace(self, gains=gains)

    # --- identity ------------------------------------------------------------------------

    def settings(self) -> dict[str, Any]:
        """What the rows depend on, as JSON data: every field but ``runs`` (a study
        resumed with more runs extends the same draws), and the formats' versions."""
        data = dataclasses.asdict(self)
        del data["runs"]
        data["format"] = RESULTS_FORMAT
        data["opfric"] = __version__
        loaded: dict[str, Any] = json.loads(json.dumps(data, allow_nan=False))
        return loaded

    def digest(self) -> str:
        """A short hash of :meth:`settings` (names the study's Dask tasks)."""
        text = json.dumps(self.settings(), sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:12]


def _standard_errors(name: str, value: ArrayLike, size: int) -> FloatArray:
    """``value`` as (size,) standard errors: numbers >= 0, or ``nan`` where none."""
    try:
        se = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ShapeError(name, (), f"({size},) numbers") from None
    if se.shape != (size,):
        raise ShapeError(name, se.shape, f"({size},)")
    if np.any(np.isinf(se)) or np.any(se[~np.isnan(se)] < 0):
        raise GainError(name, se.tolist(), "non-negative (nan: none)")
    return se


# --- the draws and one simulation -----------------------------------------------------


#: the most factors :func:`draw_scales` draws at once (``runs * 3 * nv``; 800 MB of float64)
MAX_DRAWS = 100_000_000


def draw_scales(nv: int, *, runs: int, spread: float | ArrayLike, seed: int | None) -> FloatArray:
    """The multiplicative factors of the study, shape (runs, 3, nv): sigma0, fc, fv.

    One generator seeded by ``seed`` draws all of them, run after run, so the first
    ``k`` runs of a study of ``runs > k`` equal a study of ``k`` runs.

    Args:
        nv: the number of joints.
        runs: how many plants.
        spread: the standard deviation of the log of the factors: a scalar, or (3, nv).
        seed: the generator's seed (a non-negative integer; ``None``: fresh entropy).

    Raises:
        GainError: ``nv``, ``runs`` or ``seed`` not an integer in range (``nv`` at most
            the joints opfric loads, ``runs * 3 * nv`` at most :data:`MAX_DRAWS`),
            ``spread`` negative or not finite.
        ShapeError: ``spread`` neither a scalar nor (3, nv).
    """
    nv = integer("nv", nv, minimum=1, maximum=MAX_JOINTS)
    runs = integer("runs", runs, minimum=0, maximum=MAX_DRAWS // (3 * nv))
    if seed is not None:
        seed = integer("seed", seed, minimum=0)
    spreads = np.asarray(_frozen("spread", spread), dtype=float)
    if spreads.ndim != 0 and spreads.shape != (3, nv):
        raise ShapeError("spread", spreads.shape, f"a scalar or (3, {nv}): sigma0, fc, fv")
    if np.any(spreads < 0):
        raise GainError("spread", spreads.tolist(), "non-negative")
    rng = np.random.default_rng(seed)
    normal = rng.standard_normal((runs, 3, nv))
    scaled: FloatArray = np.exp(spreads * normal)
    return scaled


def mismatched_plant(nominal: DahlFriction, scale: FloatArray) -> DahlFriction:
    """The nominal Dahl model with ``sigma0``, ``fc``, ``fv`` scaled by ``scale`` rows."""
    return DahlFriction(
        sigma0=nominal.sigma0 * scale[0], fc=nominal.fc * scale[1], fv=nominal.fv * scale[2]
    )


def _build_scenario(spec: StudySpec) -> Scenario:
    robot = load_robot(spec.robot, tip=spec.tip, locked_joints=dict(spec.locks))
    g = spec.gains
    nominal = None if spec.friction is None else DahlFriction(*spec.friction)
    scen = build_scenario(
        robot, friction=nominal, kp=g.kp, kv=g.kv, k0=g.k0, dt=g.dt, duration=spec.duration
    )
    return dataclasses.replace(scen, plant=scen.friction, plant_name="dahl")


@functools.lru_cache(maxsize=4)
def study_scenario(spec: StudySpec) -> Scenario:
    """The scenario of ``spec`` (its plant: the nominal Dahl model), built once per process.

    Raises:
        OpfricError: the robot, tip, locks, friction or gains are not usable (the
            message names them).
    """
    return _build_scenario(spec)


@dataclass(frozen=True)
class StudyRow:
    """One run of one law on one drawn plant.

    Attributes:
        run: the draw's number (0-based).
        seed: the study's seed.
        law: the compensation's name.
        factors: the plant's factors of ``sigma0``, ``fc``, ``fv``, shape (3, nv).
        error: |y_d - y_ss| over the last second (norm over the output's components:
            [m] for a position task), ``nan`` if the run failed.
        ripple: peak-to-peak output over the last second, norm over the components.
        settled: |y_d - y| stayed inside the 1e-3 band for the whole last second
            (:attr:`opfric.Metrics.settled`).
        saturated: fraction of samples with any joint torque clipped.
        status: ``"complete"``, or why the run stopped (a failed run keeps its row).
    """

    run: int
    seed: int
    law: str
    factors: FloatArray
    error: float
    ripple: float
    settled: bool
    saturated: float
    status: str

    def record(self, joints: Sequence[str]) -> dict[str, str]:
        """The row as CSV fields (floats in their shortest exact form)."""
        rec = {"run": str(self.run), "seed": str(self.seed), "law": self.law}
        for kind, row in zip(FACTOR_KINDS, self.factors, strict=True):
            for joint, value in zip(joints, row, strict=True):
                rec[f"{kind}_factor_{joint}"] = repr(float(value))
        rec.update(
            error=repr(self.error),
            ripple=repr(self.ripple),
            settled=str(self.settled).lower(),
            saturated=repr(self.saturated),
            status=" ".join(self.status.split()),
        )
        return rec

    @classmethod
    def from_record(cls, rec: Mapping[str, str], joints: Sequence[str]) -> StudyRow:
        """The row of CSV fields ``rec`` (see :meth:`record`).

        Raises:
            ValueError: a field is not of its type.
        """
        factors = np.array(
            [[float(rec[f"{kind}_factor_{j}"]) for j in joints] for kind in FACTOR_KINDS]
        )
        if rec["settled"] not in ("true", "false"):
            raise ValueError(f"settled must be true or false; got {rec['settled']!r}")
        return cls(
            run=int(rec["run"]),
            seed=int(rec["seed"]),
            law=rec["law"],
            factors=factors,
            error=float(rec["error"]),
            ripple=float(rec["ripple"]),
            settled=rec["settled"] == "true",
            saturated=float(rec["saturated"]),
            status=rec["status"],
        )


def columns(joints: Sequence[str]) -> list[str]:
    """The CSV columns of a study on an arm with these joints."""
    factors = [f"{kind}_factor_{j}" for kind in FACTOR_KINDS for j in joints]
    return ["run", "seed", "law", *factors, "error", "ripple", "settled", "saturated", "status"]


def simulate_one(spec: StudySpec, run: int, law: str, factors: Matrix) -> StudyRow:
    """Run ``law`` on the plant scaled by ``factors`` (3, nv): the unit of a study's work.

    A run that stops early (divergence, singularity) is a row with a ``nan`` error and
    its status; so is a law that cannot be built for this arm. An interrupted run is not
    a result: its :class:`~opfric.exceptions.SimulationInterruptedError` propagates.
    """
    scen = study_scenario(spec)
    scale = np.asarray(factors, dtype=float)
    plant = mismatched_plant(scen.friction, scale)
    nan = float("nan")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", OpfricWarning)  # saturation is a column
        try:
            traj = dataclasses.replace(scen, plant=plant).run(law, sensor=spec.sensor)
        except SimulationInterruptedError:
            raise
        except SimulationError as exc:
            part = exc.trajectory
            saturated = part.metrics(window=WINDOW).saturated_fraction if part else nan
            status = part.status if part is not None else str(exc)
            return StudyRow(run, spec.seed, law, scale, nan, nan, False, saturated, status)
        except OpfricError as exc:
            return StudyRow(run, spec.seed, law, scale, nan, nan, False, nan, f"error: {exc}")
    m = traj.metrics(window=WINDOW)
    return StudyRow(
        run=run,
        seed=spec.seed,
        law=law,
        factors=scale,
        error=float(np.linalg.norm(traj.y_desired[-1] - m.y_ss)),
        ripple=float(np.linalg.norm(m.ripple)),
        settled=m.settled,
        saturated=m.saturated_fraction,
        status=traj.status,
    )


# --- the study ---------------------------------------------------------------------------


@dataclass(frozen=True)
class StudyProgress:
    """Where a study stands, passed to ``progress`` after every row (and once at the start).

    Attributes:
        done: rows finished, those resumed from the file included.
        total: rows of the study (runs x laws).
        resumed: rows that were already in the file.
        elapsed: seconds since this call started computing.
    """

    done: int
    total: int
    resumed: int
    elapsed: float

    @property
    def rate(self) -> float:
        """Rows computed per second in this call (0 before the first)."""
        computed = self.done - self.resumed
        return computed / self.elapsed if computed and self.elapsed > 0 else 0.0

    @property
    def left(self) -> float:
        """Estimated seconds to the end (``nan`` before the first row)."""
        return (self.total - self.done) / self.rate if self.rate > 0 else float("nan")


@dataclass(frozen=True)
class StudyResult:
    """What :func:`run_study` returns.

    Attributes:
        rows: one :class:`StudyRow` per (run, law), sorted by run then law.
        missing: ``(run, law, why)`` of the rows that could not be computed (a worker
            lost too often, ...): rerunning with the same ``out`` retries them.
        resumed: how many rows came from ``out``.
        out: the results file (``None`` if the rows were kept in memory only).
        elapsed: wall-clock seconds of the call.
        joints: the arm's joint names (the columns of the factors).
    """

    rows: list[StudyRow]
    missing: list[tuple[int, str, str]]
    resumed: int
    out: Path | None
    elapsed: float
    joints: list[str]

    def summaries(self) -> list[StudySummary]:
        """The per-law distribution of the steady-state error."""
        return summarise(self.rows)


def _resumed_rows(
    records: Sequence[Mapping[str, str]],
    spec: StudySpec,
    joints: Sequence[str],
    scales: FloatArray,
    path: Path,
) -> dict[tuple[int, str], StudyRow]:
    rows: dict[tuple[int, str], StudyRow] = {}
    for number, rec in enumerate(records, start=3):
        try:
            row = StudyRow.from_record(rec, joints)
        except (KeyError, ValueError) as exc:
            raise StudyFileError(str(path), f"line {number} cannot be read: {exc}") from None
        if row.run >= spec.runs or row.law not in spec.compensations:
            continue  # kept in the file, outside this call's study
        if row.run < 0 or not np.array_equal(row.factors, scales[row.run]):
            raise StudyFileError(
                str(path),
                f"line {number}: run {row.run} has factors {row.factors.tolist()} but seed "
                f"{spec.seed} draws {scales[row.run].tolist()} (the file was edited)",
            )
        rows.setdefault((row.run, row.law), row)
    return rows


def run_study(
    spec: StudySpec,
    *,
    out: str | Path | None = None,
    client: Client | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Callable[[StudyProgress], None] | None = None,
    retries: int = 2,
) -> StudyResult:
    """Run the study ``spec`` on Dask, streaming its rows to ``out``.

    Args:
        spec: what to run.
        out: the results CSV (see :mod:`.study_results`); rows already there are kept and
            not computed again, so an interrupted study resumes where it stopped. ``None``
            keeps the rows in memory only.
        client: a ``distributed.Client`` to run on (left open).
        workers: without ``client`` or ``scheduler``, the number of worker processes of a
            ``LocalCluster`` on 127.0.0.1 (default: this machine's cores).
        scheduler: the address ``tcp://HOST:PORT`` of a running Dask scheduler.
        progress: called with a :class:`StudyProgress` at the start and after every row.
        retries: how often Dask reruns a task whose worker failed it.

    Returns:
        The :class:`StudyResult`.

    Raises:
        OpfricError: bad settings, robot or file (before anything runs);
            ``ClusterError`` when the cluster cannot be started or reached.
        KeyboardInterrupt: interrupted; every row finished before is in ``out``.
    """
    from .study_dask import check_where, compute, study_client

    started = time.perf_counter()
    if not isinstance(spec, StudySpec):
        raise WrongTypeError("spec", spec, "StudySpec")
    check_where(client=client, workers=workers, scheduler=scheduler)
    if progress is not None and not callable(progress):
        raise WrongTypeError("progress", progress, "function of a StudyProgress, or None")
    if isinstance(retries, bool) or not isinstance(retries, int) or retries < 0:
        raise GainError("retries", retries, "a non-negative integer")
    scen = study_scenario(spec)  # bad robots, gains or friction fail here, not in a worker
    joints = list(scen.robot.joint_names)
    scales = draw_scales(scen.robot.nv, runs=spec.runs, spread=spec.spread, seed=spec.seed)
    todo = [(run, law) for run in range(spec.runs) for law in spec.compensations]
    store = (
        None if out is None else ResultsFile(out, settings=spec.settings(), columns=columns(joints))
    )
    rows: dict[tuple[int, str], StudyRow] = {}
    missing: list[tuple[int, str, str]] = []
    try:
        if store is not None:
            rows = _resumed_rows(store.open(), spec, joints, scales, store.path)
        resumed = len(rows)
        pending = [t for t in todo if t not in rows]

        def report() -> None:
            if progress is not None:
                elapsed = time.perf_counter() - started
                progress(StudyProgress(len(rows), len(todo), resumed, elapsed))

        report()
        if pending:
            args = [(run, law, _matrix(scales[run])) for run, law in pending]
            with (
                study_client(
                    client=client, workers=workers, scheduler=scheduler, tasks=len(pending)
                ) as c,
                contextlib.closing(
                    compute(c, simulate_one, spec, args, key=spec.digest(), retries=retries)
                ) as results,
            ):
                for (run, law, _), row, why in results:
                    if row is None:
                        missing.append((run, law, why))
                        continue
                    if store is not None:
                        store.append(row.record(joints))
                    rows[(run, law)] = row
                    report()
    finally:
        if store is not None:
            store.close()
    order = {law: i for i, law in enumerate(spec.compensations)}
    return StudyResult(
        rows=sorted(rows.values(), key=lambda r: (r.run, order[r.law])),
        missing=sorted(missing),
        resumed=resumed,
        out=None if store is None else store.path,
        elapsed=time.perf_counter() - started,
        joints=joints,
    )


def _matrix(arr: FloatArray) -> Matrix:
    return tuple(tuple(float(v) for v in row) for row in arr)
