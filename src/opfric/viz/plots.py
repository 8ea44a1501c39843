"""Matplotlib figures of runs: outputs against time, observer error, a summary.

Figures are drawn on matplotlib's Agg canvas without pyplot, so nothing here changes
the backend of an interactive session, and matplotlib is imported only inside the
functions (``import opfric`` stays light).

- :func:`outputs_figure`: every output component against time with its target, in the
  manner of the paper's Figs. 3-5, and the paper's reported steady state if given;
- :func:`observer_error_figure`: ``|zhat - z|`` on a log scale against the proven
  bound ``c1 exp(-c2 t)`` after (11);
- :func:`summary_figure`: steady-state error and ripple per controller and sensor.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .._validation import FloatArray

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ..experiments.paper import ExperimentResult, ObserverCheck
    from ..sim import Trajectory

_DPI = 110
_SHORT_LABELS = {
    "none": "plain law",
    "viscous": "(18) viscous",
    "coulomb": "(17) viscous\n+ Coulomb",
    "dahl": "(7)-(9) Dahl\nobserver",
}
_SENSOR_COLOURS = {"ideal": "tab:blue", "encoder": "tab:orange", "paper": "0.55"}


def _figure(width: float, height: float, rows: int = 1, cols: int = 1) -> tuple[Figure, list[Axes]]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, squeeze=False)
    return fig, [ax for row in axes for ax in row]


def save_figure(fig: Figure, path: str | Path) -> Path:
    """Write ``fig`` as a PNG (or the format of ``path``'s suffix); returns the path."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=_DPI, metadata={"Software": None} if out.suffix == ".png" else None)
    return out


def _component_names(traj: Trajectory) -> list[str]:
    dim = traj.y.shape[1]
    if dim == 6:
        return ["x [m]", "y [m]", "z [m]", "roll [rad]", "pitch [rad]", "yaw [rad]"]
    return [f"y{i + 1} [m]" for i in range(dim)]


def outputs_figure(
    traj: Trajectory,
    *,
    title: str = "",
    reported: FloatArray | None = None,
    labels: Sequence[str] | None = None,
) -> Figure:
    """Each output component against time, with its target (dashed).

    Args:
        traj: the run.
        title: the figure's title.
        reported: the paper's steady-state output (dotted), shape (dim,), if any.
        labels: the y-axis label of each component (default ``y1 [m]``, ``y2 [m]``, ...
            or the pose components for 6).
    """
    dim = traj.y.shape[1]
    names = list(labels) if labels is not None else _component_names(traj)
    fig, axes = _figure(6.4, 1.0 + 1.6 * dim, rows=dim)
    for i, ax in enumerate(axes):
        ax.plot(traj.t, traj.y[:, i], color="tab:blue", lw=1.4, label="simulated")
        ax.plot(traj.t, traj.y_desired[:, i], color="k", lw=1.0, ls="--", label="target")
        if reported is not None:
            ax.axhline(
                float(reported[i]), color="tab:red", lw=1.0, ls=":", label="paper (real arm)"
            )
        ax.set_ylabel(names[i])
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    axes[0].legend(loc="best", fontsize="small")
    if title:
        fig.suptitle(title)
    return fig


def observer_error_figure(
    traj: Trajectory, check: ObserverCheck | None = None, *, title: str = ""
) -> Figure:
    """``|zhat - z|`` on a log scale, against the bound ``c1 exp(-c2 t)``.

    Left (only with ``check``): a companion run from deflected bristles
    (:func:`~opfric.experiments.observer_check`), its bound, and this run over the same
    time. Right: this run over its whole duration. When it starts with
    ``zhat(0) = z(0)``, as the paper's runs do, the bound is 0 and what is left is the
    sampling error of the digital loop.

    Args:
        traj: the run with the Dahl observer.
        check: the companion run and its bound.
        title: the figure's title.
    """
    err = np.linalg.norm(traj.z_hat - traj.z, axis=1)
    shown = err > 0
    fig, axes = _figure(10.0 if check is not None else 6.4, 3.8, cols=2 if check else 1)
    run_label = "this run, zhat(0) = z(0): sampling error only"
    if check is not None:
        ax = axes[0]
        ok = check.error > 0
        floor = float(np.min(check.error[ok])) if ok.any() else 1e-12
        visible = check.bound >= 0.1 * floor
        ax.semilogy(
            check.t[ok],
            check.error[ok],
            color="tab:orange",
            lw=1.4,
            label=f"from deflected bristles, |ztilde(0)| = {check.error[0]:.2g} rad",
        )
        ax.semilogy(
            check.t[visible],
            check.bound[visible],
            color="k",
            ls="--",
            lw=1.0,
            label=f"bound c1 exp(-c2 t), c1 = {check.c1:.2g} rad, c2 = {check.c2:.3g}/s",
        )
        near = shown & (traj.t <= check.t[-1])
        ax.semilogy(traj.t[near], err[near], color="tab:blue", lw=1.0, label=run_label)
        ax.set_title("decay from a wrong estimate, down to the sampling floor", fontsize="medium")
    ax = axes[-1]
    ax.semilogy(traj.t[shown], err[shown], color="tab:blue", lw=1.0, label=run_label)
    ax.set_title("the whole run", fontsize="medium")
    for a in axes:
        a.set_xlabel("t [s]")
        a.set_ylabel("|zhat - z| [rad]")
        a.grid(True, which="both", alpha=0.3)
        a.legend(loc="upper right", fontsize="small")
    if title:
        fig.suptitle(title)
    return fig


def summary_figure(results: Sequence[ExperimentResult], *, title: str = "") -> Figure:
    """Steady-state error norm and ripple per controller (groups) and sensor (bars).

    The left panel adds the paper's reported error (its steady state against the
    target) for the controllers it reports; both panels are on a log scale.
    """
    comps = list(dict.fromkeys(r.compensation for r in results))
    sensors = list(dict.fromkeys(r.sensor for r in results))
    by_key = {(r.compensation, r.sensor): r for r in results}
    fig, (ax_err, ax_rip) = _figure(10.0, 4.2, cols=2)
    groups = np.arange(len(comps))
    series = [*sensors, "paper"]
    width = 0.8 / len(series)
    for j, name in enumerate(series):
        errs, rips = [], []
        for c in comps:
            if name == "paper":
                any_run = next(r for r in results if r.compensation == c)
                rep = any_run.reported
                y_d = any_run.trajectory.y_desired[-1]
                errs.append(float(np.linalg.norm(y_d - rep.y)) if rep is not None else np.nan)
                rips.append(np.nan)
            else:
                r = by_key.get((c, name))
                errs.append(r.diagnosis.error if r is not None else np.nan)
                rips.append(r.diagnosis.ripple if r is not None else np.nan)
        offset = groups - 0.4 + width * (j + 0.5)
        colour = _SENSOR_COLOURS.get(name)
        label = "paper (real arm)" if name == "paper" else f"{name} sensor"
        ax_err.bar(offset, errs, width, color=colour, label=label)
        if name != "paper":
            ax_rip.bar(offset, rips, width, color=colour, label=label)
    labels = [_SHORT_LABELS.get(c, c) for c in comps]
    for ax, ylabel in ((ax_err, "|y_d - y_ss| [m]"), (ax_rip, "ripple, peak-to-peak [m]")):
        ax.set_yscale("log")
        ax.set_xticks(groups, labels, fontsize="small")
        ax.set_ylabel(ylabel)
        ax.grid(True, axis="y", which="both", alpha=0.3)
    ax_err.set_title("steady-state error (mean over the last 1 s)", fontsize="medium")
    ax_rip.set_title("ripple over the last 1 s", fontsize="medium")
    ax_err.legend(loc="lower left", fontsize="small")
    if title:
        fig.suptitle(title)
    return fig
