"""The candidate values of each optimistic pose a refinement binds (`sgplan.solve.refine`): free
poses, inspection and grasp poses from the streams, and put poses with the spots they serve,
chosen together when a skeleton puts several objects into one place."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import shapely
from shapely.geometry import Point
from shapely.geometry.base import BaseGeometry

from sgplan.compile import PoseSymbol
from sgplan.compile.costs import pose_anchors
from sgplan.motion import clear_of_placed, grasp_poses, inspection_poses, placements, sample_poses_in_place
from sgplan.motion.streams import Draw, put_region_of
from sgplan.solve.binding import XY, Binding, Findings, World, arg
from sgplan.solve.together import Together


@dataclass
class PoseCandidates:
    bind: Binding
    found: Findings  # a clash of puts and the poses it covers are written here
    spots: dict[tuple[str, XY], XY] = field(default_factory=dict)  # (object, robot xy) -> where it is put
    together: dict[str, dict[str, XY]] = field(default_factory=dict)  # place -> the spots chosen together for its objects

    def draw(self, hazards: Mapping[str, float]) -> Draw:
        """What every pose stream of this refinement takes."""
        return Draw(hazards, self.bind.rng, self.bind.samples, self.bind.forbidden)

    def for_move(self, sym: PoseSymbol, here: XY, hazards: Mapping[str, float], w: World, i: int) -> list[XY]:
        """Candidates for the pose the move at step i drives to, from `here`."""
        toward = self._toward(i)
        p = self.bind.problem
        draw = self.draw(hazards)
        if sym.kind == "grasp":
            assert sym.object is not None
            return grasp_poses(p.scene, p.robot, sym.object, draw, held=w.held_set, placed=w.placed_at, from_xy=here,
                               toward=toward, cache=self.bind.regions)
        if sym.kind == "put":
            return self._puts(sym, here, w, i, draw)
        if sym.kind == "start":
            cands = [p.robot.start_xy]
        elif sym.kind == "place":
            assert sym.place is not None
            cands = sample_poses_in_place(p.scene, p.robot, sym.place, draw, held=w.held_set, placed=w.placed_at)
        else:
            assert sym.object is not None
            cands = inspection_poses(p.scene, p.robot, sym.object, p.suspicious.get(sym.object, 0.0), draw, from_xy=here,
                                     toward=toward, held=w.held_set, placed=w.placed_at)
        return [c for c in cands if clear_of_placed(p.scene, p.robot, c, w.placed_at)]

    def _toward(self, i: int) -> XY | None:
        """Where the skeleton drives after the move at step i: the next move's target as the
        task's costs estimate it (an inspection or grasp pose at its object)."""
        task = self.bind.task
        for act in self.bind.skeleton[i + 1:]:
            if task.action(act.name).is_move:
                name = self.bind.action_target(act)
                return pose_anchors(self.bind.problem, {name: task.poses[name]})[name].xy
        return None

    def _later_spots(self, i: int, sym: PoseSymbol, w: World) -> BaseGeometry | None:
        """What the objects the skeleton puts down after step i may cover (their spot regions
        grown by their outlines' reach): a spot chosen now should leave them room."""
        p, task, later = self.bind.problem, self.bind.task, []
        for act in self.bind.skeleton[i + 1:]:
            spec = task.action(act.name)
            t = task.poses[arg(act, spec.target)] if spec.is_move else None
            if t is not None and t.kind == "put" and t.object not in (None, sym.object):
                obj = p.scene.object(t.object)  # type: ignore[arg-type]
                spots = put_region_of(p.scene, p.robot, obj.id, t.place, hazards={}, held=w.carried | {obj.id, sym.object},  # type: ignore[arg-type]
                                      placed={}, cache=self.bind.regions).spots
                later.append(spots.buffer(Point(obj.xy).hausdorff_distance(obj.outline_at())))
        return shapely.union_all(later) if later else None

    def _puts(self, sym: PoseSymbol, here: XY, w: World, i: int, draw: Draw) -> list[XY]:
        """Stand poses for a put, the spots they serve kept in `spots`. When the skeleton puts
        several objects into one place, the first of them chooses all their spots together
        (`sgplan.solve.together`); each then prefers its own and keeps off those put later."""
        p = self.bind.problem
        assert sym.object is not None and sym.place is not None
        plan = self.bind.together()
        group = plan.group(i, sym.place)
        if len(group) > 1 and group[0] == sym.object:
            chosen = plan.choose(group, sym.place, w.held_set, w.placed_at, draw)
            if not isinstance(chosen, dict):
                return self._clash(chosen)
            self.together[sym.place] = chosen
        chosen = self.together.get(sym.place, {}) if len(group) > 1 else {}
        later = group[group.index(sym.object) + 1:]
        reserved = tuple((o, chosen[o]) for o in later if o in chosen)
        later_near = plan.later_near(i, sym)
        more = draw.up_to(2 * draw.n) if later_near else draw
        pairs = placements(p.scene, p.robot, sym.object, sym.place, more, held=w.held_set, placed=w.placed_at,
                           leave=self._later_spots(i, sym, w), reserved=reserved, prefer=chosen.get(sym.object),
                           cache=self.bind.regions, from_xy=here)
        if later_near:  # spots that leave the later puts nearby some room first
            room = [plan.leaves_room(later_near, sym.object, spot, w.placed_at) for _stand, spot in pairs]
            taken = plan.takes_room(later_near, sym, pairs, room)
            if taken is not None:  # every spot takes a later put's room: that is the clash
                self.found.no_pose.setdefault(*taken)
                if taken[0] == plan.put_name(sym.object, sym.place):
                    self.guess_elsewhere(plan, i, sym, w, draw)
                return self._clash(taken)
            pairs = [ps for _r, ps in sorted(zip(room, pairs), key=lambda t: not t[0])][:draw.n]
        self.spots.update({(sym.object, stand): spot for stand, spot in pairs})
        return [stand for stand, _spot in pairs]

    def _clash(self, covered: tuple[str, Any]) -> list[XY]:
        """The skeleton's puts into one place do not all fit: no candidate, and the refinement stops."""
        self.found.no_pose.setdefault(*covered)
        self.found.clash, self.found.clash_why = True, covered[1].crowded
        return []

    def guess_elsewhere(self, plan: Together, i: int, sym: PoseSymbol, w: World, draw: Draw) -> None:
        """The object's other put poses that fail the same way join the guess (`Together.elsewhere`)."""
        for q, cover in plan.elsewhere(i, sym, w.held_set, w.placed_at, draw).items():
            self.found.no_pose.setdefault(q, cover)
