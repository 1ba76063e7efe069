"""Spots for the objects one skeleton puts into one place, chosen together.

The task level may put the goal's object and the ones moved out of its way into one place; chosen
one at a time, the first spots took the room the later objects needed. So the first of those puts
chooses them all: largest footprint first, each from the region the ones before leave and, of a
few spread-out spots, the one that leaves the next object the most room. When one finds none,
the clash says which object should go elsewhere: the largest one the goal does not ask for there.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from sgplan.compile import CompiledTask, PoseSymbol
from sgplan.goals import goal_puts
from sgplan.motion.streams import Draw, PoseCover, placements, put_region_of
from sgplan.plan import Pick
from sgplan.problem import Problem
from sgplan.task import GroundAction

XY = tuple[float, float]
LOOKAHEAD = 8  # spread-out spots per object weighed by the room they leave the next one


@dataclass(frozen=True)
class Together:
    problem: Problem
    task: CompiledTask
    skeleton: tuple[GroundAction, ...]
    forbidden: frozenset[str]
    regions: dict[tuple, Any]  # the refinement's region cache
    firm: frozenset[str] = frozenset()  # put poses not to guess dead again (`RefineOptions.firm`)

    def put_targets(self, i: int = 0) -> list[tuple[str, PoseSymbol]]:
        """The put poses the skeleton's moves from step i on drive to (name, symbol)."""
        out = []
        for act in self.skeleton[i:]:
            spec = self.task.action(act.name)
            if spec.is_move:
                assert spec.target is not None
                name = act.args[spec.target]
                if self.task.poses[name].kind == "put":
                    out.append((name, self.task.poses[name]))
        return out

    def put_name(self, obj: str | None, place: str | None) -> str:
        """The skeleton's put pose of `obj` into `place`."""
        return next(name for name, t in self.put_targets() if t.object == obj and t.place == place)

    def group(self, i: int, place: str) -> list[str]:
        """The objects the skeleton puts into `place` from step i on, in skeleton order (those
        put there before step i stand there already)."""
        out: list[str] = []
        for _name, t in self.put_targets(i):
            if t.place == place and t.object is not None and t.object not in out:
                out.append(t.object)
        return out

    def later_near(self, i: int, sym: PoseSymbol) -> list[tuple[str, str, frozenset[str]]]:
        """The skeleton's puts after step i of other objects into other places near `sym`'s,
        whose room a spot chosen now may take (its outline or the robot's stand, within reach):
        (object, place, the objects picked up before that put, gone from where they stand)."""
        p = self.problem
        assert sym.place is not None and sym.object is not None
        here = p.scene.place(sym.place).polygon
        near = 2 * (p.robot.reach + p.robot.radius) + p.scene.object(sym.object).outline_at().length / 2
        out: list[tuple[str, str, frozenset[str]]] = []
        picked: set[str] = set()
        for act in self.skeleton[i + 1:]:
            spec = self.task.action(act.name)
            if spec.yields is Pick and spec.object is not None:
                picked.add(self.task.symbols.scene_id(act.args[spec.object]))
            t = self.task.poses[act.args[spec.target]] if spec.is_move and spec.target is not None else None
            if t is None or t.kind != "put" or t.object in (None, sym.object) or t.place in (None, sym.place):
                continue
            if p.scene.place(t.place).polygon.distance(here) <= near and all(o != t.object for o, _p, _m in out):  # type: ignore[arg-type]
                out.append((t.object, t.place, frozenset(picked)))  # type: ignore[arg-type]
        return out

    def leaves_room(self, later: list[tuple[str, str, frozenset[str]]], obj: str, spot: XY, placed: Mapping[str, XY]) -> bool:
        """Whether every put of `later` keeps a non-empty region with `obj` put at `spot`."""
        p = self.problem
        there = {**placed, obj: spot}
        return all(not put_region_of(p.scene, p.robot, o, place, hazards={}, held=(gone | {o}) - {obj},
                                     placed={k: v for k, v in there.items() if k != o and k not in gone},
                                     forbidden=self.forbidden, cache=self.regions).region.is_empty for o, place, gone in later)

    def takes_room(self, later: list[tuple[str, str, frozenset[str]]], sym: PoseSymbol, pairs: list[tuple[XY, XY]],
                   room: list[bool]) -> tuple[str, PoseCover] | None:
        """When every spot of this put (`pairs`, spread over its region) leaves some later put of
        `later` no room: the put pose to give up (this one, or the later one when the goal asks
        for this), and why; None when some spot leaves room, or the goal asks for both."""
        if not pairs or any(room):
            return None
        asked = goal_puts(self.task.goal)
        if (sym.object, sym.place) not in asked:
            q, who = self.put_name(sym.object, sym.place), sym.object
            why = f"it would take the room {' and '.join(o for o, _p, _g in later)} {'needs' if len(later) == 1 else 'need'}"
        else:
            free = [(o, pl) for o, pl, _g in later if (o, pl) not in asked]
            if not free:
                return None
            o, pl = free[0]
            q = self.put_name(o, pl)
            who, why = o, f"{sym.object}, put down before, takes its room"
        if q in self.firm:
            return None
        return q, PoseCover(True, objects=(who,) if who else (), sampled=True, crowded=why)

    def choose(self, group: list[str], place: str, held: frozenset[str], placed: Mapping[str, XY],
               draw: Draw) -> dict[str, XY] | tuple[str, PoseCover]:
        """Spots for every object of `group` (skeleton order) in `place`, with `held` in the hand
        and `placed` put down before; or, when they do not all fit, the clash: the put pose to
        give up and why (a guess, `sampled`)."""
        p = self.problem
        order = sorted(group, key=lambda o: -p.scene.object(o).outline_at().area)
        chosen: dict[str, XY] = {}
        for k, o in enumerate(order):
            pairs = placements(p.scene, p.robot, o, place, draw.up_to(1 if k == len(order) - 1 else LOOKAHEAD),
                               **self._state_for(group, o, held, placed, chosen), cache=self.regions)
            if not pairs:
                alone = put_region_of(p.scene, p.robot, o, place, hazards={}, forbidden=self.forbidden, cache=self.regions,
                                      **self._state_for(group, o, held, placed, {}))
                clash = self._clash(group, place, o, order) if not alone.region.is_empty else None
                return clash if clash is not None else {}  # no room even alone, or only the goal's objects: no clash
            nxt = order[k + 1] if k + 1 < len(order) else None
            chosen[o] = pairs[0][1] if nxt is None else max(
                (spot for _stand, spot in pairs), key=lambda spot: self._room_left(group, place, nxt, held, placed, {**chosen, o: spot}))
        return chosen

    def _state_for(self, group: list[str], o: str, held: frozenset[str], placed: Mapping[str, XY], chosen: Mapping[str, XY]) -> dict[str, Any]:
        """The scene state in which `o` of `group` is put: those put before it in the skeleton
        are gone from where they stood, and the spots chosen so far are reserved."""
        before = group[:group.index(o)]
        hand = (held | frozenset(before) | {o}) - set(placed)
        still = {k: v for k, v in placed.items() if k not in before and k != o}
        return {"held": hand, "placed": still, "reserved": tuple(sorted((k, v) for k, v in chosen.items() if k != o))}

    def _room_left(self, group: list[str], place: str, o: str, held: frozenset[str], placed: Mapping[str, XY],
                   chosen: Mapping[str, XY]) -> float:
        """The area of `o`'s put region with the spots `chosen` reserved."""
        p = self.problem
        reg = put_region_of(p.scene, p.robot, o, place, hazards={}, forbidden=self.forbidden, cache=self.regions,
                            **self._state_for(group, o, held, placed, chosen))
        return float(reg.region.area)

    def _clash(self, group: list[str], place: str, stuck: str, order: list[str]) -> tuple[str, PoseCover] | None:
        """The goal's objects stay; the largest other object chosen before `stuck` found no room
        (or `stuck` itself) should go elsewhere: its put pose into `place`, and why."""
        asked = goal_puts(self.task.goal)
        movers = [o for o in order[:order.index(stuck) + 1] if (o, place) not in asked]
        if not movers:
            return None
        out = movers[0]
        q = self.put_name(out, place)
        if q in self.firm:
            return None
        others = [o for o in group if o != out]
        why = f"{', '.join(group)} do not all fit in {place}: it would take the room {' and '.join(others)} {'needs' if len(others) == 1 else 'need'}"
        return q, PoseCover(True, objects=(out,), sampled=True, crowded=why)

    def elsewhere(self, i: int, sym: PoseSymbol, held: frozenset[str], placed: Mapping[str, XY], draw: Draw,
                  most: int = 16) -> dict[str, PoseCover]:
        """The other put poses of `sym`'s object that the task has, not asked for by the goal,
        that fail as this one did, in this scene state: no region (the room taken), or every
        spot taking the room of a later put nearby. Learnt with it (guesses too): the task level
        offered the nearest places one per skeleton (six places each for three objects on mp3d)."""
        p = self.problem
        asked = goal_puts(self.task.goal)
        here = p.scene.place(sym.place).polygon  # type: ignore[arg-type]
        others = sorted(((p.scene.place(t.place).polygon.distance(here), name, t) for name, t in self.task.poses.items()  # type: ignore[arg-type]
                         if t.kind == "put" and t.object == sym.object and t.place != sym.place and (t.object, t.place) not in asked
                         and name not in self.firm), key=lambda x: (x[0], x[1]))[:most]
        out: dict[str, PoseCover] = {}
        for _d, name, t in others:
            why = self._fails(i, t, held, placed, draw)
            if why:
                out[name] = PoseCover(True, objects=(sym.object,), sampled=True, crowded=why)  # type: ignore[arg-type]
        return out

    def _fails(self, i: int, t: PoseSymbol, held: frozenset[str], placed: Mapping[str, XY], draw: Draw) -> str:
        """Why putting `t`'s object into `t`'s place now fails ("" when it does not)."""
        p = self.problem
        assert t.object is not None and t.place is not None
        reg = put_region_of(p.scene, p.robot, t.object, t.place, hazards={}, held=held | {t.object}, placed=placed,
                            forbidden=self.forbidden, cache=self.regions)
        if reg.region.is_empty:
            return f"no room in {t.place} where the skeleton has the objects"
        later = self.later_near(i, t)
        if not later:
            return ""
        pairs = placements(p.scene, p.robot, t.object, t.place, draw.up_to(4), held=held | {t.object}, placed=placed,
                           cache=self.regions)
        if pairs and not any(self.leaves_room(later, t.object, spot, placed) for _stand, spot in pairs):
            return f"it would take the room {' and '.join(o for o, _p, _g in later)} {'needs' if len(later) == 1 else 'need'}"
        return ""

