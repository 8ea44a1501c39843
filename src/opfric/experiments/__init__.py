"""Experiments as data: the paper's Section V experiment, and scenarios for any arm.

- :mod:`.scenario`: :func:`build_scenario` reads a robot's data file, fills in
  :mod:`.defaults`, applies overrides; a :class:`Scenario` builds the controllers and
  sensors and runs them.
- :mod:`.paper`: :func:`run_paper_experiments`, four controllers by two sensors.
- :mod:`.diagnosis`: why a run ended where it did, from its numbers.
- :mod:`.report`: the table and the JSON of ``opfric reproduce``.
"""

from __future__ import annotations

from .diagnosis import Diagnosis, diagnose, measured_velocity
from .paper import (
    TRACKING_MOVE_TIME,
    ExperimentResult,
    ObserverCheck,
    Reported,
    observer_check,
    paper_scenario,
    run_paper_experiments,
)
from .report import format_table, format_tracking_table, results_json
from .scenario import (
    COMPENSATION_LABELS,
    COMPENSATIONS,
    PLANT_FRICTIONS,
    SENSORS,
    VELOCITY_ESTIMATES,
    Scenario,
    build_scenario,
)

__all__ = [
    "COMPENSATIONS",
    "COMPENSATION_LABELS",
    "PLANT_FRICTIONS",
    "SENSORS",
    "TRACKING_MOVE_TIME",
    "VELOCITY_ESTIMATES",
    "Diagnosis",
    "ExperimentResult",
    "ObserverCheck",
    "Reported",
    "Scenario",
    "build_scenario",
    "diagnose",
    "format_table",
    "format_tracking_table",
    "measured_velocity",
    "observer_check",
    "paper_scenario",
    "results_json",
    "run_paper_experiments",
]
