"""opfric: end-effector pose regulation of robot arms with dynamic friction compensation.

The resolved-acceleration controller with a Dahl friction observer (and the static
baselines it is compared with), a closed-loop simulator with friction in the plant,
meshcat playback, and benchmarks, for any non-redundant arm loaded through Pinocchio.
"""

from .exceptions import OpfricError
from .robot import Robot, load_robot
from .tasks import PoseTask, PositionTask, Task

__all__ = ["OpfricError", "PoseTask", "PositionTask", "Robot", "Task", "load_robot"]
__version__ = "0.1.0"
