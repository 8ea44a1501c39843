"""Where the resolved-acceleration law must cross a singularity, transpose Jacobian does not.

From y = (0.345, 0) to (-0.345, 0) the resolved-acceleration law (7) keeps y2 = 0 and
drives the tip through the shoulder, where det J = 0; the transpose-Jacobian law swings
the arm round, clear of the singularity, and reaches the target on the other elbow branch:
its elbow turns through pi, past the URDF's +-pi limit, and opfric says so with a
JointLimitWarning (a real arm with a stop there would need another path). Both with the
Dahl observer.

    .venv/bin/python examples/transpose_jacobian.py
"""

import warnings

import opfric

robot = opfric.load_robot("pelican")
exp, fr = robot.info["experiment"], robot.info["friction"]
task = opfric.PositionTask(robot, axes="xz", max_condition=100.0)
q0 = task.inverse_kinematics(exp["start"], [0.5, 1.5])
target = [-exp["start"][0], exp["start"][1]]
plant = opfric.DahlFriction(sigma0=fr["sigma0"], fc=fr["fc"], fv=fr["fv"])

laws = {
    "resolved acceleration (7)": opfric.ResolvedAccelerationController(
        task, kp=exp["kp"], kv=exp["kv"], compensation=opfric.DahlObserver(plant, k0=exp["k0"])
    ),
    "transpose Jacobian": opfric.TransposeJacobianController(
        task, kp=400.0, kv=[6.0, 1.0], compensation=opfric.DahlObserver(plant, k0=exp["k0"])
    ),
}
for name, ctrl in laws.items():
    ctrl.set_target(target, q_guess=[-q0[0], q0[1]])
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", opfric.exceptions.OpfricWarning)
            traj = opfric.simulate(robot, ctrl, friction=plant, q0=q0, duration=5.0)
    except opfric.exceptions.SimulationError as exc:
        print(f"{name}: stopped after {exc.trajectory.duration:.2f} s: {exc}")
    else:
        print(f"{name}: final pose error {traj.metrics().final_error:.1e} m")
        for w in caught:
            print(f"  {w.category.__name__}: {w.message}")
