"""The ``opfric`` command line: ``reproduce``, ``simulate``, ``play``, ``bench``.

    opfric reproduce [--out DIR] [--sensor ideal|encoder] [--json] [--duration S]
    opfric simulate --robot NAME_OR_URDF --compensation none|viscous|coulomb|dahl
                    [--target Y...] [--start Y... | --q0 Q...] [--duration S] [--dt S]
                    [--out run.npz] [--plot run.png] ...
    opfric play run.npz [--html out.html] [--speed X]
    opfric bench [--json out.json] [--quick]

Exit codes: 0 success; 2 bad input (one line ``opfric: error: ...`` on stderr, a
traceback only with ``--debug``); 130 interrupted (Ctrl-C), after saving what was
computed to ``--out``.
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from collections.abc import Callable, Sequence
from importlib import import_module
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from .exceptions import (
    InvalidInputError,
    OpfricError,
    SimulationError,
    SimulationInterruptedError,
    TrajectoryFileError,
)

EXIT_OK = 0
EXIT_ERROR = 2
EXIT_INTERRUPTED = 130


def _err(message: str) -> None:
    print(f"opfric: {message}", file=sys.stderr, flush=True)


def _viz_function(name: str) -> Callable[..., Any] | None:
    """``opfric.viz.NAME`` if this install has it, else ``None``."""
    try:
        viz = import_module("opfric.viz")
        func: Callable[..., Any] = getattr(viz, name)
    except (ImportError, AttributeError):
        return None
    return func


def _fmt(values: Any, spec: str = ".5g") -> str:
    """``[a, b, ...]``, entries below 1e-9 in magnitude shown as 0."""
    rounded = np.round(np.ravel(np.asarray(values, dtype=float)), 9) + 0.0
    return "[" + ", ".join(format(float(v), spec) for v in rounded) + "]"


# --- reproduce ---------------------------------------------------------------------------


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from .experiments import SENSORS, format_table, paper_scenario, results_json
    from .experiments.paper import run_paper_experiments
    from .experiments.report import velocity_description
    from .experiments.scenario import COMPENSATION_LABELS
    from .viz.plots import observer_error_figure, outputs_figure, save_figure, summary_figure

    text: TextIO = sys.stderr if args.json else sys.stdout
    sensors = (args.sensor,) if args.sensor else SENSORS
    scenario = paper_scenario(duration=args.duration)
    if "encoder" in sensors:
        print(
            f"encoder velocity: {velocity_description(args.velocity, args.cutoff)}",
            file=sys.stderr,
        )
    results = run_paper_experiments(
        scenario=scenario,
        sensors=sensors,
        velocity=args.velocity,
        cutoff_hz=args.cutoff,
        progress=lambda line: print(line, file=sys.stderr, flush=True),
    )
    print(format_table(results, scenario, velocity=args.velocity, cutoff_hz=args.cutoff), file=text)

    out = Path(args.out)
    written: list[Path] = []
    to_html = None if args.no_data else _viz_function("to_html")
    if not args.no_data and to_html is None:
        _err("warning: opfric.viz.to_html is not available: no HTML players written")
    for r in results:
        label = f"{COMPENSATION_LABELS[r.compensation]}, {r.sensor} sensor"
        reported = r.reported.y if r.reported is not None else None
        written.append(
            save_figure(
                outputs_figure(r.trajectory, title=label, reported=reported), out / f"{r.name}.png"
            )
        )
        if r.observer_check is not None:
            fig = observer_error_figure(
                r.trajectory, r.observer_check, title=f"observer error, {r.sensor} sensor"
            )
            written.append(save_figure(fig, out / f"{r.name}_observer.png"))
        if not args.no_data:
            written.append(r.trajectory.save(out / f"{r.name}.npz"))
            if to_html is not None:
                try:
                    written.append(
                        Path(to_html(scenario.robot, r.trajectory, out / f"{r.name}.html"))
                    )
                except (ImportError, OpfricError) as exc:
                    _err(f"warning: no HTML player for {r.name}: {exc}")
                    to_html = None
    title = "The paper's experiment on the simulated Pelican: error and ripple per controller"
    written.append(save_figure(summary_figure(results, title=title), out / "summary.png"))
    print(f"\nwrote {len(written)} files to {out}/", file=text)
    if args.json:
        print(json.dumps(results_json(results)))
    return EXIT_OK


# --- simulate ----------------------------------------------------------------------------


def _cmd_simulate(args: argparse.Namespace) -> int:
    from .experiments import build_scenario, diagnose, measured_velocity
    from .experiments.scenario import COMPENSATION_LABELS, describe_output
    from .robot import load_robot

    robot = load_robot(args.robot, tip=args.tip, locked_joints=_locks(args.lock))
    scen = build_scenario(
        robot,
        target=args.target,
        start=args.start,
        q0=args.q0,
        plant=args.friction,
        kp=args.kp,
        kv=args.kv,
        k0=args.k0,
        dt=args.dt,
        duration=args.duration,
    )
    if scen.defaulted:
        _err(
            f"warning: robot {robot.name!r} has no data for these, so the documented defaults "
            f"of opfric.experiments.defaults are used: {'; '.join(scen.defaulted)}"
        )
    traj = scen.run(
        args.compensation,
        sensor=args.sensor,
        velocity=args.velocity,
        cutoff_hz=args.cutoff,
        out=args.out,
    )
    v_est = None
    if args.sensor != "ideal":
        sensor = scen.sensor(args.sensor, velocity=args.velocity, cutoff_hz=args.cutoff)
        v_est = measured_velocity(sensor, robot, traj)
    diag = diagnose(traj, scen, compensation=args.compensation, velocity_estimate=v_est)
    m = traj.metrics(window=1.0)
    settle = "never" if not np.isfinite(m.settling_time) else f"{m.settling_time:.3f} s"
    lines = [
        f"{robot.name}: {scen.task!r}, {COMPENSATION_LABELS[args.compensation]}, "
        f"{scen.plant_name} friction in the plant, {args.sensor} sensor, "
        f"{traj.duration:g} s at dt = {scen.dt * 1e3:g} ms",
        f"  output          {describe_output(scen.task)}",
        f"  y(0)            {_fmt(traj.y[0])}",
        f"  y_d             {_fmt(scen.target)}",
        f"  y(end)          {_fmt(traj.y[-1])}",
        f"  final error     |y_d - y| = {m.final_error:.3g}",
        f"  last 1 s        y_ss = {_fmt(m.y_ss)}, rel. error = {_fmt(m.rel_err, '.3g')}, "
        f"ripple = {_fmt(m.ripple, '.2g')}",
        f"  settling        {settle} (1e-3 band)",
        f"  peak torque     {_fmt(m.peak_torque, '.3g')} N m, clipped on "
        f"{100 * m.saturated_fraction:.1f} % of samples",
        f"  why             {diag.verdict}: {diag.explanation}",
    ]
    if args.out:
        lines.append(f"  saved           {args.out}")
    if args.plot:
        from .viz.plots import outputs_figure, save_figure

        title = f"{robot.name}: {COMPENSATION_LABELS[args.compensation]}, {args.sensor} sensor"
        save_figure(outputs_figure(traj, title=title), args.plot)
        lines.append(f"  plot            {args.plot}")
    print("\n".join(lines))
    return EXIT_OK


def _locks(specs: Sequence[str] | None) -> dict[str, float | None]:
    """``--lock JOINT`` (at neutral) or ``--lock JOINT=VALUE`` [rad or m]."""
    locks: dict[str, float | None] = {}
    for spec in specs or ():
        name, sep, value = spec.partition("=")
        try:
            locks[name] = float(value) if sep else None
        except ValueError:
            raise InvalidInputError(
                f"--lock {spec!r}: expected JOINT or JOINT=VALUE with a number"
            ) from None
    return locks


# --- play and bench ----------------------------------------------------------------------


def _cmd_play(args: argparse.Namespace) -> int:
    from .robot import load_robot
    from .sim import Trajectory

    traj = Trajectory.load(args.file)
    name = traj.settings.get("robot")
    if not isinstance(name, str) or not name:
        raise TrajectoryFileError(str(args.file), "its settings name no robot to replay it on")
    tip = traj.settings.get("tip")
    locked = traj.settings.get("locked_joints") or {}
    robot = load_robot(
        name,
        tip=tip if isinstance(tip, str) else None,
        locked_joints=dict(locked) if isinstance(locked, dict) else {},
    )
    feature = "to_html" if args.html else "play"
    func = _viz_function(feature)
    if func is None:
        _err(f"error: opfric.viz.{feature} is not available in this install of opfric")
        return EXIT_ERROR
    if args.html:
        path = func(robot, traj, args.html)
        print(f"wrote {path}")
    else:
        func(robot, traj, speed=args.speed)
    return EXIT_OK


def _cmd_bench(args: argparse.Namespace) -> int:
    try:
        bench_main: Callable[..., Any] = import_module("opfric.bench").main
    except (ImportError, AttributeError):
        _err("error: opfric bench needs opfric.bench.main, which this install does not have")
        return EXIT_ERROR
    code = bench_main(json_path=args.json, quick=args.quick)
    return code if isinstance(code, int) else EXIT_OK


def _cmd_study(args: argparse.Namespace) -> int:
    from .experiments.paper import paper_scenario
    from .experiments.study import format_study, mismatch_study, study_figure, summarise

    scen = paper_scenario()
    text = sys.stderr if args.json else sys.stdout
    runs = mismatch_study(
        scen,
        runs=args.runs,
        spread=args.spread,
        sensor=args.sensor,
        seed=args.seed,
        duration=args.duration,
        progress=lambda line: print(line, file=sys.stderr, flush=True),
    )
    summaries = summarise(runs)
    print(format_study(summaries, spread=args.spread, sensor=args.sensor), file=text)
    if args.plot:
        from .viz.plots import save_figure

        title = (
            f"Pelican, {len(runs) // len(summaries)} plants, friction spread {args.spread:g}, "
            f"{args.sensor} sensor, {args.duration or scen.duration:g} s"
        )
        save_figure(study_figure(runs, title=title), args.plot)
        print(f"wrote {args.plot}", file=text)
    if args.json:
        print(json.dumps({"summary": [s.as_dict() for s in summaries]}))
    return EXIT_OK


# --- the parser --------------------------------------------------------------------------


def _add_debug(parser: argparse.ArgumentParser, default: Any) -> None:
    parser.add_argument(
        "--debug", action="store_true", default=default, help="show tracebacks of errors"
    )


def _add_sensor_options(parser: argparse.ArgumentParser) -> None:
    from .experiments.scenario import CUTOFF_HZ, VELOCITY_ESTIMATES

    parser.add_argument(
        "--velocity",
        choices=VELOCITY_ESTIMATES,
        default="backward",
        help="encoder velocity estimate: backward difference of the quantised angle "
        "(default), or that through a first-order low-pass filter",
    )
    parser.add_argument(
        "--cutoff",
        type=float,
        default=CUTOFF_HZ,
        metavar="HZ",
        help=f"cut-off of --velocity filtered [Hz] (default {CUTOFF_HZ:g})",
    )


def _parser() -> argparse.ArgumentParser:
    from .experiments.scenario import ALL_COMPENSATIONS, PLANT_FRICTIONS, SENSORS

    parser = argparse.ArgumentParser(
        prog="opfric",
        description="End-effector pose regulation with Dahl friction compensation.",
    )
    _add_debug(parser, False)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    rep = sub.add_parser(
        "reproduce",
        help="the paper's experiments on the bundled Pelican arm",
        description="Run the paper's Section V experiment (four controllers, ideal and "
        "encoder sensors), print the table beside the paper's numbers, and write per run "
        "the trajectory (.npz), its figure, the observer-error figure, an HTML player, and "
        "a summary figure.",
    )
    _add_debug(rep, argparse.SUPPRESS)
    rep.add_argument("--out", default="out", metavar="DIR", help="output folder (default: out/)")
    rep.add_argument("--sensor", choices=SENSORS, help="only this sensor (default: both)")
    rep.add_argument(
        "--json",
        action="store_true",
        help="print one JSON object on stdout (the table and progress go to stderr)",
    )
    rep.add_argument(
        "--duration", type=float, metavar="S", help="simulated time [s] (default: 5, the paper's)"
    )
    rep.add_argument(
        "--no-data", action="store_true", help="write the figures only (no .npz, no .html)"
    )
    _add_sensor_options(rep)
    rep.set_defaults(handler=_cmd_reproduce)

    sim = sub.add_parser(
        "simulate",
        help="one closed-loop run on any arm",
        description="Simulate one run. A bundled robot's data file supplies the friction, "
        "gains, start and target; other arms get the documented defaults of "
        "opfric.experiments.defaults (with a warning). Flags override both.",
    )
    _add_debug(sim, argparse.SUPPRESS)
    sim.add_argument(
        "--robot", required=True, metavar="NAME_OR_URDF", help="'pelican', 'ur5', a.urdf"
    )
    sim.add_argument("--tip", metavar="FRAME", help="end-effector frame")
    sim.add_argument(
        "--lock",
        action="append",
        metavar="JOINT[=VALUE]",
        help="remove a joint (a gripper, ...) at the neutral position or VALUE; repeatable",
    )
    sim.add_argument(
        "--compensation",
        required=True,
        choices=ALL_COMPENSATIONS,
        help="the controller's friction term (lugre: the observer carried over to LuGre "
        "friction, beyond the paper)",
    )
    sim.add_argument("--target", nargs="+", type=float, metavar="Y", help="target output y_d")
    start = sim.add_mutually_exclusive_group()
    start.add_argument("--start", nargs="+", type=float, metavar="Y", help="start output y(0)")
    start.add_argument(
        "--q0", nargs="+", type=float, metavar="Q", help="start joint angles [rad], one per joint"
    )
    sim.add_argument(
        "--friction",
        choices=PLANT_FRICTIONS,
        help="the plant's friction (default: the data's, Dahl)",
    )
    sim.add_argument("--kp", nargs="+", type=float, help="Kp [1/s^2]: one value or one per output")
    sim.add_argument("--kv", nargs="+", type=float, help="Kv [1/s]: one value or one per output")
    sim.add_argument(
        "--k0", nargs="+", type=float, help="K0 [s rad/(kg m^2)]: one value or one per joint"
    )
    sim.add_argument("--duration", type=float, metavar="S", help="simulated time [s]")
    sim.add_argument("--dt", type=float, metavar="S", help="sampling period [s]")
    sim.add_argument("--sensor", choices=SENSORS, default="ideal", help="default: ideal")
    _add_sensor_options(sim)
    sim.add_argument("--out", metavar="RUN.npz", help="save the trajectory (also if stopped)")
    sim.add_argument("--plot", metavar="RUN.png", help="save a figure of the outputs")
    sim.set_defaults(handler=_cmd_simulate)

    play = sub.add_parser("play", help="replay a saved run in meshcat, or as an HTML file")
    _add_debug(play, argparse.SUPPRESS)
    play.add_argument("file", metavar="RUN.npz", help="a trajectory written by opfric")
    play.add_argument("--html", metavar="OUT.html", help="write a self-contained HTML player")
    play.add_argument("--speed", type=float, default=1.0, help="playback rate (default 1)")
    play.set_defaults(handler=_cmd_play)

    bench = sub.add_parser("bench", help="time the control loop")
    _add_debug(bench, argparse.SUPPRESS)
    bench.add_argument("--json", metavar="OUT.json", help="also write the results as JSON")
    bench.add_argument("--quick", action="store_true", help="fewer repetitions")
    bench.set_defaults(handler=_cmd_bench)

    study = sub.add_parser(
        "study",
        help="many runs of the paper's experiment with the plant's friction mismatched",
        description="Draw the plant's Dahl parameters around the nominal ones (each scaled "
        "by exp(spread N(0,1)), seeded), run every law on each plant, and print the "
        "distribution of the steady-state error.",
    )
    _add_debug(study, argparse.SUPPRESS)
    study.add_argument("--runs", type=int, default=20, help="plants to draw (default 20)")
    study.add_argument(
        "--spread", type=float, default=0.3, help="std of the log of each factor (default 0.3)"
    )
    study.add_argument("--sensor", choices=SENSORS, default="ideal")
    study.add_argument("--seed", type=int, default=0)
    study.add_argument("--duration", type=float, help="simulated time per run [s]")
    study.add_argument("--plot", metavar="OUT.png", help="box plot of the errors")
    study.add_argument("--json", action="store_true", help="print the summary as JSON")
    study.set_defaults(handler=_cmd_study)
    return parser


def _show_warning(
    message: Warning | str,
    category: type[Warning],
    filename: str,
    lineno: int,
    file: TextIO | None = None,
    line: str | None = None,
) -> None:
    _err(f"warning: {message}")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit code (2 for bad input, with a one-line message)."""
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: --help (0) or a usage error (2)
        return exc.code if isinstance(exc.code, int) else EXIT_ERROR
    handler: Callable[[argparse.Namespace], int] = args.handler
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _show_warning
            return handler(args)
    except SimulationError as exc:
        if args.debug:
            raise
        saved = getattr(args, "out", None) if args.command == "simulate" else None
        if isinstance(exc, SimulationInterruptedError):
            _err(f"interrupted: {exc}")
        else:
            _err(f"error: {exc}")
        if saved and exc.trajectory is not None:
            _err(f"the {len(exc.trajectory)} samples computed are saved in {saved}")
        return EXIT_INTERRUPTED if isinstance(exc, SimulationInterruptedError) else EXIT_ERROR
    except OpfricError as exc:
        if args.debug:
            raise
        _err(f"error: {exc}")
        return EXIT_ERROR
    except KeyboardInterrupt:
        _err("interrupted")
        return EXIT_INTERRUPTED


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
