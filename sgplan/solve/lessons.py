"""What a refinement learns from a move whose candidates are all spent (`sgplan.solve.refine`):
the blockers of its motion, a pose no spot of which is free and what covers it, a put that took
a later pose's room; and where the depth-first search resumes after it."""

from __future__ import annotations

from dataclasses import dataclass, replace

from shapely.geometry import Point
from shapely.geometry.base import BaseGeometry

from sgplan.goals import goal_puts
from sgplan.motion import placed_obstacles
from sgplan.motion.streams import PoseCover, free_part, pose_cover, pose_region, put_region_of
from sgplan.solve.binding import Binding, Findings, Move, arg
from sgplan.solve.candidates import PoseCandidates


@dataclass(frozen=True)
class Lessons:
    bind: Binding
    found: Findings
    poses: PoseCandidates  # its other put poses join a guess (`PoseCandidates.guess_elsewhere`)

    def conclude(self, move: Move) -> bool:
        """Learn from a move whose candidates are all spent; True when what it learnt holds
        whatever the earlier choices (a pose no spot of which is free): stop refining.

        Only a move with no successful candidate says something about its own motion.
        """
        f = self.found
        if f.clash:
            f.reason, f.crowded = f"step {move.index + 1} {move.action}: {f.clash_why}", True
            return True
        if move.moved:
            return False
        spec = self.bind.task.action(move.action.name)
        q1, q2 = arg(move.action, spec.source), arg(move.action, spec.target)
        if not move.candidates:
            f.reason = f"step {move.index + 1} {move.action}: no free pose for {q2}"
            if self._no_pose(move, q2):
                return True
            f.uncertain = True
        self._blocked(move, q1, q2)
        return False

    def _no_pose(self, move: Move, q: str) -> bool:
        """Learn what leaves a move without a candidate; True when that is a fact to stop on."""
        cover = self._cover(move)
        if cover is not None and not (cover.dead or cover.blockers) and self.bind.last and not self.near_placed(move):
            # The adaptive retries are spent: the pose is gone for every move into it. (Not
            # when an object put down earlier stands there: where it went was a choice.)
            cover = replace(cover, dead=True, sampled=True)
        if cover is not None and cover.blockers and not cover.dead:
            cover = self._park_elsewhere(move, q, cover)
            if cover.sampled:
                self.poses.guess_elsewhere(self.bind.together(), move.index, move.target, move.world, self.poses.draw({}))
        if cover is not None and (cover.dead or cover.blockers):
            self.found.no_pose[q] = cover
            self.found.new_objects |= cover.blockers - set(self.bind.task.objects)
            return True
        return False

    def _blocked(self, move: Move, q1: str, q2: str) -> None:
        """A move whose motions failed: what blocked them, or that they failed outright."""
        f = self.found
        for b in move.blockers:
            # Objects outside the task join it with the fact of what they block.
            f.blocks.add((b, q1, q2))
            if b not in self.bind.task.objects:
                f.new_objects.add(b)
                f.outside.add((q1, q2))
        if not move.blockers:
            f.failed.add((q1, q2))
            if move.candidates:
                f.ends[(q1, q2)] = (move.here, move.candidates[-1])

    def _park_elsewhere(self, move: Move, q: str, cover: PoseCover) -> PoseCover:
        """A put pose the goal does not ask for (an object set aside) that movable objects fill:
        the object goes elsewhere rather than those objects joining the task to make room (each
        then needed a place of its own: chains of 10 objects and Fast Downward's whole limit on
        mp3d). A guess, given up, as the others, when it would prove the task unsolvable."""
        sym = move.target
        if sym.kind != "put" or (sym.object, sym.place) in goal_puts(self.bind.task.goal) or q in self.bind.firm:
            return cover
        who = ", ".join(sorted(cover.blockers))
        return replace(cover, dead=True, sampled=True, blockers=frozenset(), crowded=f"{who} occupy it: set {sym.object} down elsewhere")

    def back_to(self, stack: list[Move]) -> int:
        """Where to resume after the last move's candidates are spent: the move before it, or,
        when it never had a candidate and objects put down earlier meet its pose's region, the
        latest move that chose where one of them stands (the moves between cannot change that
        the region is taken: only the stand poses and spots of other objects are theirs)."""
        move = stack[-1]
        near = self.near_placed(move) if not move.candidates else frozenset()
        self.found.crowded |= bool(near)
        for i in range(len(stack) - 2, -1, -1):
            if not near or (stack[i].target.kind == "put" and stack[i].target.object in near):
                if near:
                    self._crowded_by(stack[i], move)
                return i + 1
        return len(stack) - 1

    def _crowded_by(self, put: Move, later: Move) -> None:
        """A later pose found no room where the object of an earlier put stands now: that put
        pose (or, when it is one the goal asks for, the later pose) is dead for the next tasks
        unless a candidate still works. A guess (`sampled`), given up when it would prove the
        task unsolvable. (The task level set a box aside in the very place the goal object had
        to go, skeleton after skeleton; or drove back to its start over the object it had put.)"""
        obj, t = put.target.object, later.target
        if (obj, put.target.place) in goal_puts(self.bind.task.goal):
            q, why = self.bind.action_target(later.action), f"{obj}, put down before, takes its room"
        else:
            who = f"object {t.object}'s {t.kind} pose" if t.object else f"the robot's {t.kind} pose in {t.place}"
            q, why = self.bind.action_target(put.action), f"it would take the room {who} needs"
        self.found.no_pose.setdefault(q, PoseCover(True, objects=(obj,) if obj else (), sampled=True, crowded=why))

    def near_placed(self, move: Move) -> frozenset[str]:
        """The objects put down earlier in the skeleton that meet the target pose's region."""
        p, sym = self.bind.problem, move.target
        placed = placed_obstacles(p.scene, p.robot, move.world.placed_at)
        if not placed:
            return frozenset()
        radius = p.suspicious.get(sym.object, 0.0) if sym.object else 0.0
        region = pose_region(p.scene, p.robot, sym.kind, sym.place, sym.object, radius)
        return frozenset(ob.id for ob in placed if region is None or ob.polygon.intersects(region))

    def _cover(self, move: Move) -> PoseCover | None:
        """What leaves the target pose of a move without a free spot (None: not known)."""
        p, sym, regions = self.bind.problem, move.target, self.bind.regions
        own = frozenset([sym.object]) if sym.kind in ("grasp", "inspect") and sym.object else frozenset()
        if sym.kind == "put" and sym.object is not None and sym.place is not None:
            obj, place, held = sym.object, sym.place, p.scene.object(sym.object)
            # What to blame: every object the outline may meet with its centre in the place, and
            # every one that may take the robot's room within reach of such a centre.
            extent = Point(held.xy).hausdorff_distance(held.outline_at())
            region: BaseGeometry | None = p.scene.place(place).polygon.buffer(extent + p.robot.reach)
            free_of = lambda removed, h: not put_region_of(p.scene, p.robot, obj, place, hazards=h, held=removed, placed={},  # noqa: E731
                                                           cache=regions).region.is_empty
        else:
            radius = p.suspicious.get(sym.object, 0.0) if sym.object else 0.0
            region = pose_region(p.scene, p.robot, sym.kind, sym.place, sym.object, radius)
            free_of = lambda removed, h: not free_part(p.scene, p.robot, region, hazards=h, carried=removed).is_empty  # noqa: E731
        if region is None:
            return None
        every = frozenset(p.movable) - own
        hazards = {o: r for o, r in move.hazards.items() if o not in own}
        return pose_cover(p.scene, p.robot, free_of, region, every, every - move.world.carried, hazards)
