"""Planners: the paper's alleyway planner, registered by name in ``PLANNERS``."""

from navigator.planning import alleyway as _alleyway  # noqa: F401 -- registers "alleyway"
from navigator.planning.base import PLANNERS, Planner, PlanResult, make_planner

__all__ = ["PLANNERS", "PlanResult", "Planner", "make_planner"]
