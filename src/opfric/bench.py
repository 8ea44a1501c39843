"""Benchmarks of the control loop and the simulator (``opfric bench``).

Every time is a median over interleaved repeats, and every speed claim a ratio against a
baseline timed in the same run, because the machines are shared and noisy:

- control step: one ``ResolvedAccelerationController.step`` per compensation, against
  the *floor* (the Pinocchio calls alone that one step needs) and the *reference* (the
  same step computed with NumPy operations, straight from (7)-(9): ``backend="numpy"``);
- simulation: the real-time factor of closed-loop runs with Dahl friction in the plant,
  beside the largest deviation of the tip from a tight ``solve_ivp`` Radau reference;
- scaling: the control step and the plant step against the number of joints.
"""

from __future__ import annotations

import json
import platform
import time
from collections.abc import Callable, Sequence
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from .control import ResolvedAccelerationController
from .experiments import Scenario, build_scenario, paper_scenario
from .friction import DahlFriction
from .robot import Robot, load_robot
from .sim import simulate
from .sim.simulator import Plant

COMPENSATIONS = ("none", "viscous", "coulomb", "dahl")
TARGET_STEP_OVER_FLOOR = 3.0
TARGET_REAL_TIME = {"pelican": 20.0, "ur5": 5.0}
TARGET_DEVIATION = 1e-5  # [m]


def time_interleaved(
    functions: dict[str, Callable[[], object]], *, repeats: int = 30, number: int = 200
) -> dict[str, float]:
    """Median time per call [us] of each function, the functions timed in turn.

    Interleaving puts every function under the same load: a burst of activity from
    another process slows all of them in the same repeat, and the median discards it.
    """
    samples: dict[str, list[float]] = {name: [] for name in functions}
    for f in functions.values():  # warm-up (and numba compilation)
        for _ in range(max(10, number // 10)):
            f()
    for _ in range(repeats):
        for name, f in functions.items():
            t0 = time.perf_counter_ns()
            for _ in range(number):
                f()
            samples[name].append((time.perf_counter_ns() - t0) / number / 1e3)
    return {name: float(np.median(s)) for name, s in samples.items()}


def pelican_arm() -> Scenario:
    """The paper's experiment on the bundled Pelican (PELICAN.md)."""
    return paper_scenario()


def ur5_arm() -> Scenario:
    """ur5 with a position + roll-pitch-yaw task and the documented default friction and
    gains of :mod:`opfric.experiments.defaults` (it has no data file)."""
    return build_scenario(load_robot("ur5"))


def _controller(arm: Scenario, comp: str, backend: str) -> ResolvedAccelerationController:
    ctrl = arm.controller(comp, backend=backend, check_margins=False)
    ctrl.reset(arm.q0)
    return ctrl


def _label(arm: Scenario) -> str:
    locked = f", {len(arm.robot.locked_joints)} joints locked" if arm.robot.locked_joints else ""
    return f"{arm.robot.name}{locked}"


def floor_function(robot: Robot, q: np.ndarray, v: np.ndarray) -> Callable[[], object]:
    """The Pinocchio calls one control step needs, and nothing else: the dynamics terms,
    the frame placement, the frame Jacobian and its time variation, read out."""
    model, data, fid = robot.model, robot.data, robot.tip_id
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def floor() -> object:
        pin.computeJointJacobiansTimeVariation(model, data, q, v)
        pin.crba(model, data, q)
        pin.nonLinearEffects(model, data, q, v)
        placement = pin.updateFramePlacement(model, data, fid)
        return (
            placement.translation,
            placement.rotation,
            pin.getFrameJacobian(model, data, fid, lwa),
            pin.getFrameJacobianTimeVariation(model, data, fid, lwa),
            data.M,
            data.nle,
        )

    return floor


def bench_control_step(arm: Scenario, *, repeats: int, number: int) -> list[dict[str, Any]]:
    """Step, floor and reference times [us] for each compensation on ``arm``."""
    rng = np.random.default_rng(0)
    q = arm.robot.integrate(arm.q0, 0.05 * rng.standard_normal(arm.robot.nv))
    v = 0.3 * rng.standard_normal(arm.robot.nv)
    rows = []
    for comp in COMPENSATIONS:
        fast, ref = _controller(arm, comp, "numba"), _controller(arm, comp, "numpy")
        t = time_interleaved(
            {
                "floor": floor_function(arm.robot, q, v),
                "step": partial(fast.step, q, v),
                "reference": partial(ref.step, q, v),
            },
            repeats=repeats,
            number=number,
        )
        rows.append(
            {
                "arm": arm.robot.name,
                "task": repr(arm.task),
                "compensation": comp,
                "step_us": t["step"],
                "floor_us": t["floor"],
                "reference_us": t["reference"],
                "step_over_floor": t["step"] / t["floor"],
                "reference_over_step": t["reference"] / t["step"],
            }
        )
    return rows


def bench_simulation(
    arm: Scenario, *, duration: float, reference_duration: float
) -> dict[str, Any]:
    """Real-time factor of a closed-loop run, and its deviation from the Radau reference."""
    ctrl = _controller(arm, "dahl", "auto")
    run = partial(simulate, arm.robot, ctrl, friction=arm.plant, q0=arm.q0)
    run(duration=0.05)  # warm-up, compilation
    t0 = time.perf_counter()
    fast = run(duration=duration)
    wall = time.perf_counter() - t0
    t0 = time.perf_counter()
    ref = run(duration=reference_duration, integrator="radau")
    wall_ref = time.perf_counter() - t0
    n = len(ref)
    deviation = float(np.linalg.norm(fast.y[:n, :3] - ref.y[:, :3], axis=1).max())
    return {
        "arm": arm.robot.name,
        "duration_s": duration,
        "wall_s": wall,
        "real_time_factor": duration / wall,
        "reference_duration_s": reference_duration,
        "reference_real_time_factor": reference_duration / wall_ref,
        "max_tip_deviation_m": deviation,
        "control_rate_hz": 1.0 / ctrl.dt,
        "substeps": 2,
    }


def planar_chain(n: int) -> Robot:
    """An n-link planar arm (links of 0.2 m, 1 kg) built in code, for the scaling study."""
    model = pin.Model()
    parent, placement = 0, pin.SE3.Identity()
    for i in range(n):
        jid = model.addJoint(parent, pin.JointModelRY(), placement, f"joint{i + 1}")
        inertia = pin.Inertia.FromCylinder(1.0, 0.02, 0.2)
        inertia = pin.SE3(np.eye(3), np.array([0.0, 0.0, -0.1])).act(inertia)
        model.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
        parent, placement = jid, pin.SE3(np.eye(3), np.array([0.0, 0.0, -0.2]))
    model.addFrame(pin.Frame("tip", parent, 0, placement, pin.FrameType.OP_FRAME))
    model.effortLimit = np.full(n, 100.0)
    return Robot(model, tip="tip", name=f"chain{n}")


def bench_scaling(
    *, repeats: int, number: int, chain_lengths: Sequence[int]
) -> list[dict[str, Any]]:
    """Control step (Dahl observer) for 2, 3, 6 joints; plant step for longer chains."""
    rows: list[dict[str, Any]] = []
    z1 = load_robot(
        "z1",
        tip="link06",
        locked_joints={"joint4": 0.3, "joint5": -0.2, "joint6": 0.1, "jointGripper": 0.0},
    )
    arms = [pelican_arm(), build_scenario(z1), ur5_arm()]
    for arm in arms:
        step = _controller(arm, "dahl", "numba")
        plant = Plant(arm.robot, arm.plant)
        q, v = arm.q0, np.full(arm.robot.nv, 0.2)
        z, tau = np.zeros(arm.robot.nv), np.zeros(arm.robot.nv)
        t = time_interleaved(
            {
                "step": partial(step.step, q, v),
                "plant": partial(plant.advance, q, v, z, tau, 1e-3),
            },
            repeats=repeats,
            number=number,
        )
        rows.append(
            {"robot": _label(arm), "nv": arm.robot.nv, "step_us": t["step"], "plant_us": t["plant"]}
        )
    for n in chain_lengths:
        robot = planar_chain(n)
        fc = np.full(n, 1.0)
        plant = Plant(robot, DahlFriction(sigma0=fc / 1e-3, fc=fc, fv=0.1))
        q, v, z, tau = robot.neutral() + 0.1, np.full(n, 0.2), np.zeros(n), np.zeros(n)
        t = time_interleaved(
            {"plant": partial(plant.advance, q, v, z, tau, 1e-3)},
            repeats=repeats,
            number=number,
        )
        rows.append(
            {
                "robot": f"planar chain ({n} joints)",
                "nv": n,
                "step_us": None,
                "plant_us": t["plant"],
            }
        )
    return rows


def machine() -> dict[str, str]:
    """What the numbers were measured on."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import numba

    return {
        "cpu": cpu,
        "cores": str(len(__import__("os").sched_getaffinity(0))),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "pinocchio": pin.__version__,
        "numba": numba.__version__,
        "platform": platform.platform(),
    }


def run(*, quick: bool = False) -> dict[str, Any]:
    """All the benchmarks; ``quick`` makes every count tiny (for the test suite)."""
    repeats, number = (3, 5) if quick else (30, 200)
    pelican, ur5 = pelican_arm(), ur5_arm()
    control = bench_control_step(pelican, repeats=repeats, number=number)
    control += bench_control_step(ur5, repeats=repeats, number=number)
    if quick:
        sims = [
            bench_simulation(pelican, duration=0.1, reference_duration=0.02),
            bench_simulation(ur5, duration=0.05, reference_duration=0.01),
        ]
    else:
        sims = [
            bench_simulation(pelican, duration=10.0, reference_duration=10.0),
            bench_simulation(ur5, duration=5.0, reference_duration=5.0),
        ]
    scaling = bench_scaling(
        repeats=repeats, number=number, chain_lengths=(6, 12) if quick else (6, 12, 24, 48)
    )
    return {
        "machine": machine(),
        "quick": quick,
        "control_step": control,
        "simulation": sims,
        "scaling": scaling,
        "targets": {
            "step_over_floor_max": TARGET_STEP_OVER_FLOOR,
            "real_time_factor_min": TARGET_REAL_TIME,
            "max_tip_deviation_m": TARGET_DEVIATION,
        },
    }


def format_report(result: dict[str, Any]) -> str:
    """The tables ``opfric bench`` prints."""
    lines = ["Control step [us] (median of interleaved repeats; floor = the Pinocchio calls alone)"]
    lines.append(
        f"{'arm':8s} {'compensation':12s} {'step':>8s} {'floor':>8s} {'numpy ref':>10s} "
        f"{'step/floor':>11s} {'ref/step':>9s}"
    )
    for r in result["control_step"]:
        lines.append(
            f"{r['arm']:8s} {r['compensation']:12s} {r['step_us']:8.2f} {r['floor_us']:8.2f} "
            f"{r['reference_us']:10.2f} {r['step_over_floor']:11.2f} "
            f"{r['reference_over_step']:9.2f}"
        )
    lines.append("")
    lines.append("Simulation at 1 kHz control, Dahl friction in the plant and the Dahl observer")
    lines.append(
        f"{'arm':8s} {'sim [s]':>8s} {'wall [s]':>9s} {'x real time':>12s} "
        f"{'max |tip - Radau| [m]':>22s}"
    )
    for s in result["simulation"]:
        lines.append(
            f"{s['arm']:8s} {s['duration_s']:8.2f} {s['wall_s']:9.3f} "
            f"{s['real_time_factor']:12.1f} {s['max_tip_deviation_m']:22.2e}"
        )
    lines.append("")
    lines.append(
        "Scaling with the number of joints [us] (control step: Dahl observer; plant: 1 ms)"
    )
    lines.append(f"{'robot':26s} {'nv':>3s} {'control step':>13s} {'plant step':>11s}")
    for r in result["scaling"]:
        step = "-" if r["step_us"] is None else f"{r['step_us']:.2f}"
        lines.append(f"{r['robot']:26s} {r['nv']:3d} {step:>13s} {r['plant_us']:11.2f}")
    m = result["machine"]
    lines.append("")
    lines.append(
        f"machine: {m['cpu']}, {m['cores']} cores; Python {m['python']}, numpy {m['numpy']}, "
        f"pinocchio {m['pinocchio']}, numba {m['numba']}"
    )
    return "\n".join(lines)


def plot_scaling(result: dict[str, Any], path: str | Path) -> Path:
    """Control and plant step time against the number of joints."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    rows = result["scaling"]
    arms = [r for r in rows if r["step_us"] is not None]
    chains = [r for r in rows if r["step_us"] is None]
    fig, ax = plt.subplots(figsize=(5.5, 3.5))
    ax.plot(
        [r["nv"] for r in arms], [r["step_us"] for r in arms], "o-", label="control step (arms)"
    )
    ax.plot([r["nv"] for r in arms], [r["plant_us"] for r in arms], "s", label="plant 1 ms (arms)")
    ax.plot(
        [r["nv"] for r in chains], [r["plant_us"] for r in chains], "s--",
        label="plant 1 ms (planar chains)",
    )  # fmt: skip
    ax.set_xlabel("joints (nv)")
    ax.set_ylabel("time [us]")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ticks = sorted({r["nv"] for r in rows})
    ax.set_xticks(ticks)
    ax.xaxis.set_major_formatter(ScalarFormatter())
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def main(
    *, json_path: str | Path | None = None, quick: bool = False, plot: str | Path | None = None
) -> dict[str, Any]:
    """Run, print the tables, optionally write JSON and the scaling plot."""
    result = run(quick=quick)
    print(format_report(result))
    if json_path is not None:
        Path(json_path).write_text(json.dumps(result, indent=2))
    if plot is not None:
        plot_scaling(result, plot)
    return result
