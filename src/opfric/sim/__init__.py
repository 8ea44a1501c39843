"""Closed-loop simulation: the plant, the sensors, and the recorded trajectory."""

from .sensors import EncoderSensor, IdealSensor, Sensor
from .simulator import Plant, simulate
from .trajectory import Metrics, Trajectory

__all__ = ["EncoderSensor", "IdealSensor", "Metrics", "Plant", "Sensor", "Trajectory", "simulate"]
