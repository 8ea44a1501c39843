"""The arm over its workspace: seeded configurations, their inertia, gravity and Jacobian.

A design must hold wherever the arm may be, not only where one run starts. It draws
:data:`SAMPLES` configurations uniformly within the joint limits (seed :data:`SEED`,
:meth:`~opfric.Robot.random_configuration`), keeps those whose geometric Jacobian has a
condition number below :data:`MAX_CONDITION` (the threshold the documented defaults use
for starts and targets; a representation singularity of the orientation counts as
singular too), and records at each kept configuration ``q_k``:

- the mass matrix ``M(q_k)`` of (1) and the diagonal of its inverse,
- the gravity torque ``g(q_k)``,
- the analytical Jacobian ``J(q_k)`` of (6) and its condition number.

The arm's *reach* is the largest distance, over the drawn configurations, from the origin
of the first joint of the tip's chain to the tip: the scale of a task-space move.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .._validation import FloatArray
from ..exceptions import DesignError, SingularityError, WrongTypeError
from ..tasks.base import Task

__all__ = ["MAX_CONDITION", "MIN_REGULAR", "SAMPLES", "SEED", "Workspace", "sample_workspace"]

#: configurations drawn within the joint limits
SAMPLES = 256
#: seed of the draw (the design is reproducible)
SEED = 0
#: a configuration whose geometric Jacobian has a larger condition number is skipped
MAX_CONDITION = 100.0
#: fewer regular configurations than this: the task is singular almost everywhere
MIN_REGULAR = 16


@dataclass(frozen=True)
class Workspace:
    """The sampled configurations of a task's arm and what the design reads there.

    Attributes:
        task: the task whose Jacobian was evaluated.
        configurations: the kept configurations, shape (k, nq).
        mass_matrices: ``M(q_k)`` [kg m^2], shape (k, nv, nv).
        m_inv_diag: the diagonal of ``M(q_k)^-1`` [1/(kg m^2)], shape (k, nv).
        gravity: ``g(q_k)`` [N m], shape (k, nv).
        jacobians: the analytical Jacobians ``J(q_k)``, shape (k, dim, nv).
        condition: condition numbers of the geometric Jacobian rows, shape (k,).
        reach: the arm's reach [m] (module docstring).
        drawn: how many configurations were drawn.
        seed: the seed of the draw.
        max_condition: the condition number above which a configuration was skipped.
    """

    task: Task
    configurations: FloatArray
    mass_matrices: FloatArray
    m_inv_diag: FloatArray
    gravity: FloatArray
    jacobians: FloatArray
    condition: FloatArray
    reach: float
    drawn: int
    seed: int
    max_condition: float

    @property
    def size(self) -> int:
        """Number of kept configurations."""
        return int(self.configurations.shape[0])

    @property
    def skipped(self) -> int:
        """Number of drawn configurations skipped as singular."""
        return self.drawn - self.size

    def angles(self, index: int) -> FloatArray:
        """The joint angles [rad] of kept configuration ``index``, one per joint."""
        return self.task.robot.angles_from_q(self.configurations[index])


def _chain_origin(task: Task) -> FloatArray:
    """World position [m] of the origin of the first joint on the chain to the task frame."""
    model = task.robot.model
    joint = int(model.frames[task.frame_id].parentJoint)
    while joint > 0 and int(model.parents[joint]) > 0:
        joint = int(model.parents[joint])
    if joint == 0:  # the frame is fixed to the base: no joint moves it
        return np.zeros(3)
    origin: FloatArray = np.array(model.jointPlacements[joint].translation, dtype=float)
    return origin


def sample_workspace(
    task: Task,
    *,
    samples: int = SAMPLES,
    seed: int = SEED,
    max_condition: float = MAX_CONDITION,
) -> Workspace:
    """Draw the workspace of ``task``'s arm (see the module docstring).

    Args:
        task: the task (its robot, frame and output).
        samples: configurations to draw.
        seed: seed of the draw.
        max_condition: skip configurations whose Jacobian condition number is larger.

    Raises:
        WrongTypeError: ``task`` is not a :class:`~opfric.Task`.
        DesignError: fewer than :data:`MIN_REGULAR` regular configurations, or the task
            frame does not move.
    """
    if not isinstance(task, Task):
        raise WrongTypeError("task", task, "Task (PositionTask, PoseTask)")
    robot = task.robot
    rng = np.random.default_rng(seed)
    origin = _chain_origin(task)
    kept: list[tuple[FloatArray, FloatArray, FloatArray, FloatArray, float]] = []
    reach = 0.0
    for _ in range(samples):
        q = robot.random_configuration(rng)
        pin.framesForwardKinematics(robot.model, robot.data, q)
        tip = robot.data.oMf[task.frame_id].translation
        reach = max(reach, float(np.linalg.norm(tip - origin)))
        try:
            state = task.state(q)
        except SingularityError:  # a representation singularity of the orientation
            continue
        cond = task.condition_number(state)
        if not cond <= max_condition:
            continue
        kept.append((q, robot.mass_matrix(q), robot.gravity(q), state.jacobian, cond))
    if len(kept) < MIN_REGULAR:
        raise DesignError(
            f"only {len(kept)} of {samples} configurations of {robot.name!r} drawn within the "
            f"joint limits have a Jacobian of {task!r} with a condition number below "
            f"{max_condition:g} (at least {MIN_REGULAR} needed): check the tip frame "
            f"{task.frame!r} (it must move with every joint) or the task"
        )
    if reach <= 0.0:
        raise DesignError(f"the frame {task.frame!r} of {robot.name!r} does not move: no reach")
    masses = np.array([k[1] for k in kept])
    return Workspace(
        task=task,
        configurations=np.array([k[0] for k in kept]),
        mass_matrices=masses,
        m_inv_diag=np.array([np.diag(np.linalg.inv(m)) for m in masses]),
        gravity=np.array([k[2] for k in kept]),
        jacobians=np.array([k[3] for k in kept]),
        condition=np.array([k[4] for k in kept]),
        reach=reach,
        drawn=samples,
        seed=seed,
        max_condition=max_condition,
    )
