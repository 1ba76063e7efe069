"""The plan verifier (`verify_plan`, in `check`): replays a plan's motion sequence on the FULL scene graph and checks the
execution semantics (docs/semantics.md), independently of the motion planner.

State: robot position, held object, object positions, safe set, visited places. Free space is
the union of traversable place polygons, minus each (not held) object's footprint or disk grown
by the robot radius (objects entirely above the robot's height are none), minus the mesh's
obstacles grown by the robot radius, minus the hazard disk of each suspicious object not yet
safe; the obstacle shapes come from `sgplan.space`, as the motion level's do. Segments are checked as
segments (not only their vertices), locally: spatial-tree queries around each segment give its
candidate places. Where these are convex, the segments are clipped against them in numpy
(`sgplan.clip`) for all (segment, place) pairs of a motion step at once: a segment surely inside
traversable space, a place surely entered or surely not, and bounds on where it is first
entered come out of that; only what its error margins leave open (and non-convex places, and
small steps) is asked of GEOS, by the same predicates as before, so the verdicts do not depend
on the arithmetic (its speed: docs/performance.md, *Figures the code's comments used to carry*).

Tolerance policy (one number, `tolerance`): contact is allowed (a segment may touch a disk or run
along a boundary), a path may leave traversable space by at most `tolerance` of length (float
noise between adjacent polygons), and a place counts as visited only when the path reaches more
than `tolerance` deep into its interior, so a path along a shared boundary visits neither side.
The tolerance must be finite and within [0, MAX_TOLERANCE]: a larger slack would accept plans that
clip walls and hazards.

`Reported` holds only after a `Report` motion step executed while the robot's centre is in one of
the problem's `home` places; the action list is the planner's account and proves nothing.
"""

from sgplan.verify.check import History, Verdict, replay_steps, verify_plan
from sgplan.verify.index import SceneIndex
from sgplan.verify.visits import start_visits, visited_places

__all__ = ["History", "SceneIndex", "Verdict", "replay_steps", "start_visits", "verify_plan", "visited_places"]
