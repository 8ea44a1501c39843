"""Visualisation: meshcat playback and a self-contained HTML player, and plots.

``play(robot, traj)`` replays a run in a live meshcat viewer; ``to_html(robot, traj,
path)`` writes one HTML file that replays it offline. The names load on first use, so
``import opfric.viz`` imports neither meshcat nor matplotlib.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .player import play, to_html

__all__ = ["play", "to_html"]

_LAZY = {"play": "player", "to_html": "player"}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
