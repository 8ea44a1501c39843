"""A study over many runs: how each law copes when the plant's friction is not its model.

The paper assumes the friction parameters known exactly. Here every run draws the
plant's Dahl parameters around the controllers' nominal ones, each of ``sigma0``, ``fc``
and ``fv`` of each joint scaled by ``exp(spread * N(0, 1))`` (seeded), and runs every
law on that plant from the paper's start to its target. The controllers keep the
nominal values: (18) and (17) their ``Fv`` and ``Fc``, the observer its ``Sigma0``,
``fc`` and ``fv``. The result is the distribution of the steady-state error per law.

What theory says. The static laws (18), (17) and the plain law add no torque at rest,
so presliding friction holds them wherever ``Kp ytilde = J M^-1 Sigma0 z`` balances,
whatever the parameters. The observer's state obeys ``dx/dt = K0 u - Psi zhat + qd``:
at rest (``qd = 0``, ``Psi = 0``) it integrates ``K0 u = K0 J^-1 Kp ytilde``, so the only
point where the arm and the observer can both rest is ``ytilde = 0``, with or without a
mismatch. A mismatch does not stop the Dahl law at a wrong pose; it slows its approach
(``tests/test_study.py`` checks both).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._validation import FloatArray, positive_scalar
from ..exceptions import ChoiceError, GainError, SimulationError
from ..friction import DahlFriction
from .scenario import COMPENSATIONS, SENSORS, Scenario


@dataclass(frozen=True)
class StudyRun:
    """One run of the study.

    Attributes:
        index: the draw's number (0-based).
        scale: the factors applied to the plant's ``sigma0``, ``fc``, ``fv``, shape (3, nv).
        compensation: the law.
        error: |y_d - y_ss| over the last second [m] (``nan`` if the run failed).
        ripple: peak-to-peak |y| over the last second, norm over components [m].
        status: the trajectory's status (``"complete"`` or why it stopped).
    """

    index: int
    scale: FloatArray
    compensation: str
    error: float
    ripple: float
    status: str


@dataclass(frozen=True)
class StudySummary:
    """The distribution of the steady-state error of one law over the study's runs [m]."""

    compensation: str
    runs: int
    failed: int
    median: float
    p90: float
    worst: float
    within_1mm: float  # fraction of the runs

    def as_dict(self) -> dict[str, Any]:
        """Plain data for JSON."""
        return dataclasses.asdict(self)


def draw_scales(nv: int, *, runs: int, spread: float, seed: int) -> FloatArray:
    """The multiplicative factors of the study, shape (runs, 3, nv): sigma0, fc, fv."""
    rng = np.random.default_rng(seed)
    scales: FloatArray = np.exp(spread * rng.standard_normal((runs, 3, nv)))
    return scales


def mismatched_plant(nominal: DahlFriction, scale: FloatArray) -> DahlFriction:
    """The nominal Dahl model with ``sigma0``, ``fc``, ``fv`` scaled by ``scale`` rows."""
    return DahlFriction(
        sigma0=nominal.sigma0 * scale[0], fc=nominal.fc * scale[1], fv=nominal.fv * scale[2]
    )


def mismatch_study(
    scenario: Scenario,
    *,
    runs: int = 20,
    spread: float = 0.3,
    compensations: Sequence[str] = COMPENSATIONS,
    sensor: str = "ideal",
    seed: int = 0,
    duration: float | None = None,
    progress: Callable[[str], None] | None = None,
) -> list[StudyRun]:
    """Run every law on ``runs`` plants drawn around the nominal friction.

    Args:
        scenario: the experiment (its ``friction`` is the controllers' nominal model).
        runs: how many plants to draw.
        spread: standard deviation of the log of each factor (0.3: about +-30 %).
        compensations: the laws to run.
        sensor: ``"ideal"`` or ``"encoder"``.
        seed: seed of the draws (the same seed gives the same plants).
        duration: simulated time per run [s] (default: the scenario's).
        progress: called with one line before each plant.

    Returns:
        One :class:`StudyRun` per (draw, law); a run that stops early is kept with a
        ``nan`` error and its status.
    """
    if not isinstance(runs, int) or runs < 1:
        raise GainError("runs", runs, "a positive integer")
    if not np.isfinite(spread) or spread < 0:
        raise GainError("spread", spread, "a non-negative number")
    for c in compensations:
        if c not in COMPENSATIONS:
            raise ChoiceError("compensation", c, COMPENSATIONS)
    if sensor not in SENSORS:
        raise ChoiceError("sensor", sensor, SENSORS)
    dur = scenario.duration if duration is None else positive_scalar("duration", duration)
    scales = draw_scales(scenario.robot.nv, runs=runs, spread=spread, seed=seed)
    out: list[StudyRun] = []
    started = time.perf_counter()
    for i, scale in enumerate(scales):
        if progress is not None:
            progress(f"[{i + 1}/{runs}] plant {i + 1} ({time.perf_counter() - started:.0f} s)")
        plant = mismatched_plant(scenario.friction, scale)
        scen = dataclasses.replace(scenario, plant=plant, plant_name="dahl")
        for comp in compensations:
            try:
                traj = scen.run(comp, sensor=sensor, duration=dur)
            except SimulationError as exc:
                status = exc.trajectory.status if exc.trajectory is not None else str(exc)
                out.append(StudyRun(i, scale, comp, float("nan"), float("nan"), status))
                continue
            m = traj.metrics(window=1.0)
            error = float(np.linalg.norm(traj.y_desired[-1] - m.y_ss))
            out.append(
                StudyRun(i, scale, comp, error, float(np.linalg.norm(m.ripple)), traj.status)
            )
    return out


def summarise(runs: Sequence[StudyRun]) -> list[StudySummary]:
    """Median, 90th percentile and worst steady-state error per law (failed runs apart)."""
    summaries = []
    for comp in dict.fromkeys(r.compensation for r in runs):
        errors = np.array([r.error for r in runs if r.compensation == comp])
        ok = errors[np.isfinite(errors)]
        nan = float("nan")
        summaries.append(
            StudySummary(
                compensation=comp,
                runs=int(errors.size),
                failed=int(errors.size - ok.size),
                median=float(np.median(ok)) if ok.size else nan,
                p90=float(np.percentile(ok, 90)) if ok.size else nan,
                worst=float(ok.max()) if ok.size else nan,
                within_1mm=float(np.mean(ok < 1e-3)) if ok.size else 0.0,
            )
        )
    return summaries


def format_study(summaries: Sequence[StudySummary], *, spread: float, sensor: str) -> str:
    """The table ``opfric study`` prints."""
    from .scenario import COMPENSATION_LABELS

    lines = [
        f"Friction mismatch study: plant sigma0, fc, fv each scaled by exp({spread:g} N(0,1)) "
        f"per joint; the laws keep the nominal values; {sensor} sensor.",
        "steady-state error |y_d - y_ss| over the last 1 s [m]",
        f"{'controller':30s} {'runs':>5s} {'failed':>6s} {'median':>9s} {'90 %':>9s} "
        f"{'worst':>9s} {'< 1 mm':>7s}",
    ]
    for s in summaries:
        lines.append(
            f"{COMPENSATION_LABELS[s.compensation]:30s} {s.runs:5d} {s.failed:6d} "
            f"{s.median:9.2e} {s.p90:9.2e} {s.worst:9.2e} {100 * s.within_1mm:6.0f}%"
        )
    return "\n".join(lines)


def study_figure(runs: Sequence[StudyRun], *, title: str) -> Any:
    """Box plot of the steady-state error per law (log scale)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .scenario import COMPENSATION_LABELS

    comps = list(dict.fromkeys(r.compensation for r in runs))
    data = [
        [max(r.error, 1e-15) for r in runs if r.compensation == c and np.isfinite(r.error)]
        for c in comps
    ]
    fig, ax = plt.subplots(figsize=(7.0, 3.8))
    ax.boxplot(data, whis=(0, 100))
    ax.set_xticks(range(1, len(comps) + 1), [COMPENSATION_LABELS[c] for c in comps], fontsize=8)
    ax.set_yscale("log")
    ax.set_ylabel("|y_d - y_ss| [m]")
    ax.axhline(1e-3, color="grey", ls=":", lw=1)
    ax.set_title(title, fontsize=10)
    ax.grid(True, axis="y", which="both", alpha=0.3)
    fig.tight_layout()
    return fig
