"""OMPL adapter: RRTConnect inside a free-space polygon, returning plain tuples.

Everything OMPL allocates stays local to `ompl_path` and its helpers, so nanobind sees no leaked instances at
exit. Every call seeds OMPL's random numbers with the caller's seed (see `_ompl`).
"""

from __future__ import annotations

import math

import shapely
from shapely.geometry.base import BaseGeometry

from sgplan.choices import CHOICES
from sgplan.errors import InputError

XY = tuple[float, float]
STATE_SPACES = CHOICES["state_space"]


def check_state_space(name: str) -> None:
    """InputError unless `name` is one of the option table's state spaces."""
    if name not in STATE_SPACES:
        raise InputError(f"unknown state space {name!r} (known: {', '.join(STATE_SPACES)})")


def _ompl(seed: int):  # -> (ou, ob, og)
    """OMPL's modules, its random numbers seeded with `seed` for the call about to be made.

    OMPL draws every sampler's seed from one process-wide generator. Seeding it again before
    each call makes a call's path depend on its own seed only, not on the calls made before it
    in the process, so a batch of goals in one process plans what separate processes plan.
    Seeding after the first sampler exists logs an error ("will not lead to deterministic
    sampling"), which is silenced: it still restarts the generator, which is what is wanted."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(int(seed) & 0x7FFFFFFF or 1)
    ou.setLogLevel(ou.LOG_WARN)
    return ou, ob, og


def ompl_path(
    free: BaseGeometry,
    start: XY,
    goal: XY,
    *,
    seed: int = 0,
    time_limit: float = 1.0,
    resolution: float = 0.05,
    state_space: str = "rv2",
    turning_radius: float = 1.0,
) -> tuple[XY, ...] | None:
    """A collision-free polyline from start to goal inside `free`, or None.

    `resolution` is the absolute spacing (metres) of the validity checks along motions; the
    caller still checks every returned segment exactly with shapely.
    """
    check_state_space(state_space)
    ou, ob, og = _ompl(seed)
    shapely.prepare(free)
    x0, y0, x1, y1 = free.bounds
    extent = max(x1 - x0, y1 - y0, 1e-9)
    se2 = state_space != "rv2"
    space = _space(ob, free.bounds, state_space, turning_radius)
    ss = _setup(og, space, free, se2, resolution, extent)
    heading = math.atan2(goal[1] - start[1], goal[0] - start[0])
    ss.setStartAndGoalStates(_state(space, start, se2, heading), _state(space, goal, se2, heading))
    planner = og.RRTConnect(ss.getSpaceInformation())
    planner.setRange(max(extent / 8.0, resolution * 4))
    ss.setPlanner(planner)
    solved = ss.solve(float(time_limit))
    if not solved or not ss.haveExactSolutionPath():
        return None
    ss.simplifySolution(min(0.5, float(time_limit)))
    path = ss.getSolutionPath()
    pts = _polyline(path, se2, resolution)
    del path, ss, planner, space
    if not pts:
        return None
    return (tuple(start), *pts[1:-1], tuple(goal))  # exact end points


def _space(ob, bounds: tuple[float, float, float, float], state_space: str, turning_radius: float):  # type: ignore[no-untyped-def]
    """The state space, bounded by the free space's box."""
    x0, y0, x1, y1 = bounds
    b = ob.RealVectorBounds(2)
    b.setLow(0, x0)
    b.setHigh(0, x1)
    b.setLow(1, y0)
    b.setHigh(1, y1)
    if state_space == "rv2":
        space = ob.RealVectorStateSpace(2)
    elif state_space == "dubins":
        space = ob.DubinsStateSpace(turning_radius)
    else:
        space = ob.ReedsSheppStateSpace(turning_radius)
    space.setBounds(b)
    return space


def _setup(og, space, free: BaseGeometry, se2: bool, resolution: float, extent: float):  # type: ignore[no-untyped-def]
    """A SimpleSetup whose states are valid inside `free`, checked every `resolution` metres."""

    def valid(state) -> bool:  # type: ignore[no-untyped-def]
        if se2:
            return bool(shapely.intersects_xy(free, state.getX(), state.getY()))
        return bool(shapely.intersects_xy(free, state[0], state[1]))

    ss = og.SimpleSetup(space)
    ss.setStateValidityChecker(valid)
    si = ss.getSpaceInformation()
    # The resolution is a fraction of the space's maximum extent.
    span = space.getMaximumExtent() if hasattr(space, "getMaximumExtent") else extent
    si.setStateValidityCheckingResolution(min(0.01, max(resolution / max(span, 1e-9), 1e-5)))
    return ss


def _state(space, xy: XY, se2: bool, heading: float):  # type: ignore[no-untyped-def]
    s = space.allocState()
    if se2:
        s.setXY(float(xy[0]), float(xy[1]))
        s.setYaw(heading)
    else:
        s[0], s[1] = float(xy[0]), float(xy[1])
    return s


def _polyline(path, se2: bool, resolution: float) -> tuple[XY, ...]:  # type: ignore[no-untyped-def]
    if se2:
        # Curves become polylines dense enough that the chord error stays at the resolution.
        length = path.length()
        path.interpolate(max(2, int(math.ceil(length / max(resolution * 4, 1e-3))) + 1))
        return tuple((float(s.getX()), float(s.getY())) for s in path.getStates())
    return tuple((float(s[0]), float(s[1])) for s in path.getStates())
