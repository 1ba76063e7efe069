"""`city`: a KITTI-scale street grid — roads and sidewalks tiled by cells of a few metres,
objects along the roadsides, and short narrow lanes through some blocks that a single object's
hazard disk closes. Buildings are simply absent (not places), so the map is one component of
traversable streets.
"""

from __future__ import annotations

import math

import numpy as np

from sgplan.scene.generators.lattice import Label, ObjectSpec, build_scene, tile
from sgplan.scene.model import Region, SceneGraph

UNIT = 2.0  # metres per lattice cell
SIDEWALK, ROAD = 1, 2
N_BLOCKS = 12  # blocks per axis
BLOCK_TOTAL = 352  # summed block length per axis, in cells: fixes the place count across seeds
BLOCK_MIN = 20
N_AVENUES = 5  # streets per axis with a 4-cell road; the others have a 2-cell road
N_LANES = 24
LANE_BARREL_RADIUS = 0.35
# Hazard radius that closes a lane: the barrel sits 0.45 m from one wall of a 2 m lane.
LANE_HAZARD = 1.75
SPACING = 3.5  # minimum distance between roadside objects (two inflated car disks span 2.8 m)


def _axis(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[tuple[int, int]]]:
    """1-D profile of one axis: kind (0 block, 1 sidewalk, 2 road), street index, block index."""
    widths = BLOCK_MIN + rng.multinomial(BLOCK_TOTAL - BLOCK_MIN * N_BLOCKS, [1 / N_BLOCKS] * N_BLOCKS)
    avenues = set(rng.choice(N_BLOCKS + 1, size=N_AVENUES, replace=False).tolist())
    kind: list[int] = []
    street: list[int] = []
    block: list[int] = []
    spans: list[tuple[int, int]] = []  # [start, end) of each block
    for s in range(N_BLOCKS + 1):
        road = 4 if s in avenues else 2
        for k in [SIDEWALK] + [ROAD] * road + [SIDEWALK]:
            kind.append(k)
            street.append(s)
            block.append(-1)
        if s < N_BLOCKS:
            start = len(kind)
            for _ in range(int(widths[s])):
                kind.append(0)
                street.append(-1)
                block.append(s)
            spans.append((start, len(kind)))
    return np.array(kind), np.array(street), np.array(block), spans


def generate(seed: int, size: int | None = None) -> SceneGraph:
    rng = np.random.default_rng(seed)
    ckind, cstreet, cblock, cspans = _axis(rng)  # columns (x)
    rkind, rstreet, rblock, rspans = _axis(rng)  # rows (y)
    nh = nv = N_BLOCKS + 1
    regions, inter0 = _street_regions(nh, nv)
    CS, RS = np.meshgrid(cstreet, rstreet)
    terrain, region, both = _streets(np.meshgrid(ckind, rkind), (CS, RS), inter0, nh, nv)
    lanes = _lanes(rng, regions, terrain, region, cspans, rspans)
    labels, specs = _labels(terrain, region, {lane[0] for lane in lanes})
    tiling = tile(labels, specs)
    objects, lane_meta = _lane_barrels(rng, lanes)
    objects.extend(_roadside(rng, tiling.owner, terrain, region, CS, RS, both, nh, nv))
    target = int(rng.integers(1290, 1371))
    objects = objects[:target]
    return build_scene(
        "city",
        tiling,
        specs,
        UNIT,
        regions,
        objects,
        metadata={"generator": f"city seed={seed}", "narrow_lanes": " ".join(lane_meta), "lane_hazard_radius": str(LANE_HAZARD)},
    )


def _street_regions(nh: int, nv: int) -> tuple[list[Region], int]:
    """One region per street (horizontal, then vertical) and per intersection; the index of the
    first intersection's."""
    regions = [Region(f"R{i}", f"street H{i}") for i in range(nh)]
    regions += [Region(f"R{nh + j}", f"street V{j}") for j in range(nv)]
    inter0 = len(regions)
    regions += [Region(f"R{inter0 + i * nv + j}", f"intersection H{i}/V{j}") for i in range(nh) for j in range(nv)]
    return regions, inter0


def _streets(kinds, streets, inter0: int, nh: int, nv: int):  # type: ignore[no-untyped-def]
    """Terrain and region per cell of the street grid (blocks: region -1), and the mask of the
    intersections' cells."""
    (CK, RK), (CS, RS) = kinds, streets  # each of shape (ny, nx)
    in_c, in_r = CS >= 0, RS >= 0
    terrain = np.zeros(CS.shape, dtype=np.int64)
    region = np.full(CS.shape, -1, dtype=np.int64)
    both = in_c & in_r
    terrain[both] = np.where((CK[both] == ROAD) | (RK[both] == ROAD), ROAD, SIDEWALK)
    region[both] = inter0 + RS[both] * nv + CS[both]
    vonly = in_c & ~in_r
    terrain[vonly] = CK[vonly]
    region[vonly] = nh + CS[vonly]
    honly = in_r & ~in_c
    terrain[honly] = RK[honly]
    region[honly] = RS[honly]
    return terrain, region, both


def _lanes(rng, regions: list[Region], terrain, region, cspans, rspans) -> list[tuple[int, bool, int, int, int]]:  # type: ignore[no-untyped-def]
    """Narrow lanes: one cell wide, straight through a block between the two streets around it,
    cut into `terrain` and `region` (a region each, appended to `regions`); (region, vertical,
    fixed coordinate, start, end) per lane."""
    lanes: list[tuple[int, bool, int, int, int]] = []
    chosen = rng.choice(N_BLOCKS * N_BLOCKS, size=N_LANES, replace=False)
    for b in sorted(chosen.tolist()):
        bi, bj = divmod(b, N_BLOCKS)
        (x0, x1), (y0, y1) = cspans[bj], rspans[bi]
        vertical = bool(rng.integers(2))
        lo, hi = (x0, x1) if vertical else (y0, y1)
        at = int(rng.integers(lo + 4, hi - 4))
        rid = len(regions)
        regions.append(Region(f"R{rid}", f"lane {len(lanes)}"))
        if vertical:
            terrain[y0:y1, at] = ROAD
            region[y0:y1, at] = rid
            lanes.append((rid, True, at, y0, y1))
        else:
            terrain[at, x0:x1] = ROAD
            region[at, x0:x1] = rid
            lanes.append((rid, False, at, x0, x1))
    return lanes


def _labels(terrain, region, lane_regions: set[int]):  # type: ignore[no-untyped-def]
    """The lattice's label per cell (-1: no place) and the label specs: one per (region, terrain)."""
    key = np.where(region >= 0, region * 3 + terrain, -1)
    uniq, inv = np.unique(key, return_inverse=True)
    labels = inv.reshape(region.shape) - (1 if uniq[0] == -1 else 0)
    specs = []
    for k in uniq:
        if k < 0:
            continue
        reg, ter = divmod(int(k), 3)
        kind = "road" if reg in lane_regions or ter == ROAD else "sidewalk"
        specs.append(Label(kind, f"R{reg}", max_w=2, max_h=2))
    return labels, specs


def _lane_barrels(rng, lanes: list[tuple[int, bool, int, int, int]]) -> tuple[list[ObjectSpec], list[str]]:  # type: ignore[no-untyped-def]
    """One barrel per lane, beside its middle; and the `O:R` pairs of the scene's metadata."""
    objects: list[ObjectSpec] = []
    lane_meta = []
    for rid, vertical, at, s0, s1 in lanes:
        mid = int(rng.integers(s0 + 2, s1 - 2))
        side = bool(rng.integers(2))
        off = 0.45 if side else UNIT - 0.45
        along = (mid + 0.25 + 0.5 * rng.random()) * UNIT
        x, y = (at * UNIT + off, along) if vertical else (along, at * UNIT + off)
        lane_meta.append(f"O{len(objects)}:R{rid}")
        objects.append(ObjectSpec("barrel", float(x), float(y), LANE_BARREL_RADIUS))
    return objects, lane_meta


def _roadside(rng, owner, terrain, region, CS, RS, both, nh, nv) -> list[ObjectSpec]:  # type: ignore[no-untyped-def]
    """Cars on the outer road cells, bins and poles on sidewalks by the block edge; one per place."""
    cand = _roadside_cells(terrain, region, CS, both, nh, nv)
    out: list[ObjectSpec] = []
    used: set[int] = set()
    near: dict[tuple[int, int], list[ObjectSpec]] = {}
    for idx in rng.permutation(len(cand)).tolist():
        y, x, vertical, kind, toward = cand[idx]
        o = int(owner[y, x])
        if o in used:
            continue
        used.add(o)
        spec = _roadside_object(rng, y, x, vertical, kind, toward)
        # keep footprints apart so two of them never pinch off a sliver of free space
        gx, gy = int(spec.x // SPACING), int(spec.y // SPACING)
        if any(
            math.dist((spec.x, spec.y), (q.x, q.y)) < SPACING
            for i in (-1, 0, 1)
            for j in (-1, 0, 1)
            for q in near.get((gx + i, gy + j), ())
        ):
            continue
        near.setdefault((gx, gy), []).append(spec)
        out.append(spec)
    return out


def _roadside_cells(terrain, region, CS, both, nh: int, nv: int) -> list[tuple[int, int, bool, str, int]]:  # type: ignore[no-untyped-def]
    """(y, x, vertical street, "sidewalk" | "road", side of the neighbour it stands toward) of the
    street cells an object may stand in: a sidewalk beside a building (never in front of a lane
    mouth), a road beside a sidewalk."""
    ny, nx = terrain.shape
    street = (region >= 0) & (region < nh + nv) & ~both
    empty = region < 0

    def tt(c: tuple[int, int]) -> int:
        return -1 if not _inside(c, ny, nx) or empty[c] else int(terrain[c])

    cand = []
    for y, x in zip(*np.nonzero(street)):
        y, x = int(y), int(x)
        vertical = bool(CS[y, x] >= 0)
        # the two neighbours across the street axis
        n_lo = (y, x - 1) if vertical else (y - 1, x)
        n_hi = (y, x + 1) if vertical else (y + 1, x)
        if terrain[y, x] == SIDEWALK:
            if _inside(n_lo, ny, nx) and empty[n_lo]:
                cand.append((y, x, vertical, "sidewalk", -1))
            elif _inside(n_hi, ny, nx) and empty[n_hi]:
                cand.append((y, x, vertical, "sidewalk", +1))
        elif tt(n_lo) == SIDEWALK:
            cand.append((y, x, vertical, "road", -1))
        elif tt(n_hi) == SIDEWALK:
            cand.append((y, x, vertical, "road", +1))
    return cand


def _roadside_object(rng, y: int, x: int, vertical: bool, kind: str, toward: int) -> ObjectSpec:  # type: ignore[no-untyped-def]
    """The object of one candidate cell: offset across the street from the cell's low edge, and
    a position along it."""
    if kind == "sidewalk":
        label = "trash_bin" if rng.random() < 0.5 else "pole"
        radius = 0.3 if label == "trash_bin" else 0.15
        across = 0.4 if toward < 0 else UNIT - 0.4
    else:
        label, radius = "car", 1.1
        across = 1.3 if toward < 0 else UNIT - 1.3
    along = 0.3 + 1.4 * rng.random()
    px, py = (x * UNIT + across, y * UNIT + along) if vertical else (x * UNIT + along, y * UNIT + across)
    return ObjectSpec(label, float(px), float(py), radius)


def _inside(c: tuple[int, int], ny: int, nx: int) -> bool:
    return 0 <= c[0] < ny and 0 <= c[1] < nx


BUILDING_HEIGHT = 12.0  # m
MESH_EDGE = 4.0  # m: faces subdivided to this size, as a reconstructed mesh would be


def mesh(scene: SceneGraph):  # type: ignore[no-untyped-def]
    """The city's buildings (every cell without a place) and the street-level floor plate, as
    one trimesh subdivided like a reconstructed mesh."""
    from sgplan.scene.generators.meshes import cell_boxes, empty_cells, floor_plate, to_mesh

    x0, y0, _x1, _y1 = scene.bounds
    buildings = cell_boxes(empty_cells(scene, UNIT), UNIT, (x0, y0), 0.0, BUILDING_HEIGHT)
    return to_mesh([floor_plate(scene), *buildings], max_edge=MESH_EDGE)
