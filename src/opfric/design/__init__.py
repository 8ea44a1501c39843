"""Gains that come from the arm: its inertia over the workspace, its effort limits, its
friction and the sample period (:func:`design_controller`, ``opfric design``).

- :mod:`.workspace`: seeded configurations within the joint limits, and the inertia,
  gravity and Jacobian the design reads there;
- :mod:`.gains`: the rules for Kp, Kv and K0, each with the constraint that decides it;
- :mod:`.design`: the :class:`Design` result, its report and its controller;
- :mod:`.gains_file`: gains files (TOML), written by ``opfric design --out`` and read by
  :func:`load_gains`.
"""

from __future__ import annotations

from .design import Design, default_design, design_controller
from .gains_file import Gains, load_gains
from .workspace import Workspace, sample_workspace

__all__ = [
    "Design",
    "Gains",
    "Workspace",
    "default_design",
    "design_controller",
    "load_gains",
    "sample_workspace",
]
