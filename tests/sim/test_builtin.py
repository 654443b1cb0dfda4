from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from navigator.sim.builtin import builtin_course, list_builtin_courses
from navigator.sim.course import Barrel, CourseError, Wall, load_course, write_course
from navigator.sim.generate import GeneratorParams, generate_course
from navigator.sim.judge import Judge, Outcome
from navigator.types import Pose2D

# The brute-force checker of test_generate.py (tests are not a package: load it by path).
_spec = importlib.util.spec_from_file_location(
    "generate_checks", Path(__file__).with_name("test_generate.py")
)
assert _spec is not None
assert _spec.loader is not None
checks = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(checks)


def test_the_named_courses_exist() -> None:
    assert list_builtin_courses() == [
        "dead-end",
        "follow",
        "potholes",
        "s-curve",
        "short",
        "slalom",
        "straight",
    ]


@pytest.mark.parametrize("name", list_builtin_courses())
def test_builtin_courses_are_valid_and_round_trip(tmp_path: Path, name: str) -> None:
    course = builtin_course(name)
    assert course.name == name
    assert course.description
    assert len(course.lines) == 2
    path = tmp_path / f"{name}.yaml"
    write_course(course, path)
    assert load_course(path) == course


@pytest.mark.parametrize("name", [n for n in list_builtin_courses() if n != "dead-end"])
def test_builtin_courses_leave_a_passable_gap(name: str) -> None:
    course = builtin_course(name)
    route = np.array(course.route)
    for thing in (*course.obstacles, *course.potholes):
        assert not isinstance(thing, Wall)
        _, foot, normal = checks.project(route, np.array([thing.x, thing.y]))
        gap = checks.free_gap_at(course, foot, normal)
        assert gap >= GeneratorParams().required_gap - 2 * checks.STEP


def test_dead_end_is_closed() -> None:
    course = builtin_course("dead-end")
    (wall,) = course.obstacles
    assert isinstance(wall, Wall)
    assert wall.points == ((15.0, 2.0), (15.0, -2.0))  # beyond both lines at +-1.5


def test_straight_and_slalom_by_hand() -> None:
    straight = builtin_course("straight")
    assert straight.route == tuple((0.25 * i, 0.0) for i in range(121))
    assert straight.obstacles == (Barrel(10.0, 0.6, 0.3, 0.95), Barrel(20.0, -0.6, 0.3, 0.95))
    slalom = builtin_course("slalom")
    assert [o.y for o in slalom.obstacles] == [0.55, -0.55, 0.55, -0.55, 0.55]  # type: ignore[union-attr]


def test_short_is_the_seeded_forty_metre_course() -> None:
    short = builtin_course("short")
    assert short.route_length == pytest.approx(40.0, abs=1e-3)
    assert short.route == generate_course("autonomous", 7, length=40.0).route


def test_follow_leader_runs_ahead() -> None:
    course = builtin_course("follow")
    assert course.leader is not None
    judge = Judge(course)
    # Following 3 m behind the leader's centre at its own speed never collides.
    for n in range(1, 6001):
        t = 0.01 * n
        outcome = judge.step(t, Pose2D(min(1.0 * t, 44.5), 0.0, 0.0))
        if outcome is not None:
            break
    assert judge.outcome is Outcome.FINISHED


def test_unknown_name_lists_the_names() -> None:
    with pytest.raises(CourseError, match=r"did you mean 's-curve'\? known: dead-end, follow"):
        builtin_course("s_curve")
