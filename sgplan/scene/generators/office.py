"""`office`: an office floor — rows of rooms on both sides of corridors, joined by a spine
corridor; each room opens on its corridor through a door, a narrow (1 m) place in the wall.
Walls are absent cells (not places). Objects stand inside rooms, clear of walls and doors."""

from __future__ import annotations

import math

import numpy as np

from sgplan.errors import SceneError
from sgplan.scene.generators.lattice import Label, ObjectSpec, build_scene, tile
from sgplan.scene.model import Region, SceneGraph

UNIT = 0.5  # metres per lattice cell
WALL = 1  # cells
CORRIDOR = 4  # corridor width in cells (2 m)
ROOM_H = 12  # room depth in cells (6 m)
ROOM_WIDTHS = (10, 12, 14, 16)  # 5-8 m
DOOR = 2  # door width in cells (1 m)
N_WINGS = 3
LENGTH = 96  # length of a wing's corridor in cells (48 m); gives ~557 places
N_OBJECTS = 28
OBJECT_KINDS = (("chair", 0.3), ("table", 0.45), ("plant", 0.25), ("box", 0.3), ("cabinet", 0.4), ("printer", 0.35))


Room = tuple[int, int, int, int, tuple[int, int]]  # x0, y0, w, h (cells), door cell


def generate(seed: int, size: int | None = None) -> SceneGraph:
    rng = np.random.default_rng(seed)
    labels, specs, regions, rooms = _floor_plan(rng)
    tiling = tile(labels, specs)
    objects = _furniture(rng, rooms)
    return build_scene("office", tiling, specs, UNIT, regions, objects, metadata={"generator": f"office seed={seed}"})


def _floor_plan(rng):  # type: ignore[no-untyped-def]
    """The lattice's labels (-1: wall), their specs, the regions and the rooms: a spine corridor,
    and per wing a corridor with a row of rooms on each side, each with its door."""
    spine = CORRIDOR
    wing_h = 2 * ROOM_H + CORRIDOR + 2 * WALL
    nx = spine + WALL + LENGTH
    ny = N_WINGS * wing_h + (N_WINGS - 1) * WALL
    labels = np.full((ny, nx), -1, dtype=np.int64)
    specs: list[Label] = []
    regions: list[Region] = []
    rooms: list[Room] = []

    def new_label(terrain: str, region: str, mw: int, mh: int) -> int:
        specs.append(Label(terrain, region, max_w=mw, max_h=mh))
        return len(specs) - 1

    spine_region = "R0"
    regions.append(Region(spine_region, "corridor spine"))
    labels[:, :spine] = new_label("floor", spine_region, 4, 4)
    for w in range(N_WINGS):
        y0 = w * (wing_h + WALL)
        cy = y0 + ROOM_H + WALL  # corridor rows [cy, cy + CORRIDOR)
        rid = f"R{len(regions)}"
        regions.append(Region(rid, f"corridor {w}"))
        # the wing corridor runs into the spine through the spine's wall
        labels[cy:cy + CORRIDOR, spine:nx] = new_label("floor", rid, 4, 4)
        for upper in (False, True):
            ry = cy + CORRIDOR + WALL if upper else y0
            x = spine + WALL
            while True:
                rw = int(rng.choice(ROOM_WIDTHS))
                if x + rw > nx:
                    rw = nx - x
                if rw < min(ROOM_WIDTHS):
                    break
                rid = f"R{len(regions)}"
                regions.append(Region(rid, f"room {len(rooms)}"))
                labels[ry:ry + ROOM_H, x:x + rw] = new_label("floor", rid, 4, 4)
                dx = x + int(rng.integers(1, rw - DOOR))
                dy = cy + CORRIDOR if upper else cy - WALL
                labels[dy:dy + WALL, dx:dx + DOOR] = new_label("door", rid, DOOR, WALL)
                rooms.append((x, ry, rw, ROOM_H, (dx, dy)))
                x += rw + WALL
    return labels, specs, regions, rooms


def _furniture(rng, rooms: list[Room]) -> list[ObjectSpec]:  # type: ignore[no-untyped-def]
    """N_OBJECTS objects in random rooms, clear of the walls, the doors and each other."""
    objects: list[ObjectSpec] = []
    tries = 0
    while len(objects) < N_OBJECTS:
        tries += 1
        if tries > 100_000:  # cannot happen with these dimensions; fail loudly rather than loop
            raise SceneError("office generator could not place its objects")
        x0, y0, w, h, (dx, dy) = rooms[int(rng.integers(len(rooms)))]
        label, radius = OBJECT_KINDS[int(rng.integers(len(OBJECT_KINDS)))]
        margin = 1.2  # metres from every wall, so the gap to a wall stays passable
        px = rng.uniform(x0 * UNIT + margin, (x0 + w) * UNIT - margin)
        py = rng.uniform(y0 * UNIT + margin, (y0 + h) * UNIT - margin)
        door = ((dx + DOOR / 2) * UNIT, (dy + WALL / 2) * UNIT)
        if math.dist((px, py), door) < 2.5:
            continue
        if any(math.dist((px, py), (o.x, o.y)) < 2.2 for o in objects):
            continue
        objects.append(ObjectSpec(label, float(px), float(py), radius))
    return objects


WALL_HEIGHT = 2.5  # m
LINTEL = (2.1, WALL_HEIGHT)  # a door's opening ends 2.1 m above the floor


TABLE = (1.2, 0.5, 0.72, 0.04, 0.05)  # length, depth, top height, top thickness, leg side (m)


def mesh(scene: SceneGraph):  # type: ignore[no-untyped-def]
    """The office's walls (every cell without a place, and a ring around the floor), a lintel
    over each door (above any robot's height band), a table in the corner of each room farthest
    from its door (a top on four legs: a robot lower than the top passes between the legs) and
    the floor plate, as one trimesh."""
    from sgplan.scene.generators.meshes import Box, cell_boxes, empty_cells, floor_plate, to_mesh

    x0, y0, x1, y1 = scene.bounds
    walls = cell_boxes(empty_cells(scene, UNIT), UNIT, (x0, y0), 0.0, WALL_HEIGHT)
    t = WALL * UNIT
    ring = [Box(x0 - t, y0 - t, x1 + t, y0, 0.0, WALL_HEIGHT), Box(x0 - t, y1, x1 + t, y1 + t, 0.0, WALL_HEIGHT),
            Box(x0 - t, y0, x0, y1, 0.0, WALL_HEIGHT), Box(x1, y0, x1 + t, y1, 0.0, WALL_HEIGHT)]
    lintels = [Box(*p.polygon.bounds, *LINTEL) for p in scene.places if p.terrain == "door"]
    return to_mesh([floor_plate(scene), *walls, *ring, *lintels, *furniture(scene)])


def furniture(scene: SceneGraph) -> list:  # list[Box]
    """The tables of the office's mesh: per room a top (first) and its four legs."""
    return [b for room in _rooms(scene) for b in _table(*room)]


def _rooms(scene: SceneGraph) -> list[tuple[tuple[float, float, float, float], tuple[float, float]]]:
    """(bounds of the room's floor, centre of its door) for every room with a door."""
    floor: dict[str, list] = {}
    doors: dict[str, tuple[float, float]] = {}
    for p in scene.places:
        if p.region is None:
            continue
        if p.terrain == "door":
            doors[p.region] = p.centroid
        else:
            floor.setdefault(p.region, []).append(p.polygon)
    import shapely

    return [(tuple(shapely.union_all(floor[r]).bounds), d) for r, d in sorted(doors.items()) if r in floor]  # type: ignore[misc]


def _table(bounds: tuple[float, float, float, float], door: tuple[float, float]):  # type: ignore[no-untyped-def]
    from sgplan.scene.generators.meshes import Box

    length, depth, top, thick, leg = TABLE
    x0, y0, x1, y1 = bounds
    right = abs(door[0] - x1) > abs(door[0] - x0)  # the corner away from the door
    up = abs(door[1] - y1) > abs(door[1] - y0)
    tx0 = x1 - length if right else x0
    ty0 = y1 - depth if up else y0
    tx1, ty1 = tx0 + length, ty0 + depth
    legs = [Box(x, y, x + leg, y + leg, 0.0, top) for x in (tx0, tx1 - leg) for y in (ty0, ty1 - leg)]
    return [Box(tx0, ty0, tx1, ty1, top, top + thick), *legs]
