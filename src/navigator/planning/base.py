"""The planner plugin interface and its registry.

A planner turns one fused polar histogram into a steering command. Each registered name
maps to a factory taking the whole :class:`~navigator.config.NavigatorConfig`, so a planner
precomputes what it needs (tables, gains) once, at start-up.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

from navigator.config import NavigatorConfig
from navigator.registry import Registry
from navigator.types import PolarHistogram, SteeringCommand


class PlanResult(Protocol):
    """What every planner returns: the command, the heading it steers to, and why."""

    @property
    def command(self) -> SteeringCommand:
        """Speed and turning rate to send."""
        ...

    @property
    def heading(self) -> float:
        """Direction [rad] the planner chose (0 ahead, left positive)."""
        ...

    @property
    def reason(self) -> str:
        """One line for people: what was chosen, or why the vehicle stops."""
        ...


class Planner(Protocol):
    """Plans one cycle from a fused histogram; holds no state between cycles."""

    def plan(self, histogram: PolarHistogram) -> PlanResult:
        """Decide speed and turning rate for this histogram."""
        ...


PlannerFactory = Callable[[NavigatorConfig], Planner]

PLANNERS: Registry[PlannerFactory] = Registry("planner")


def make_planner(name: str, config: NavigatorConfig) -> Planner:
    """Build the planner registered as ``name`` for ``config``."""
    return PLANNERS.get(name)(config)
