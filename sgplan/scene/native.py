"""The native scene format `sgplan-scene/1` (JSON): read and write."""

from __future__ import annotations

import json
import operator
import sys
from collections.abc import Mapping
from itertools import chain, repeat
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from shapely.geometry import Polygon

from sgplan.errors import SceneError
from sgplan.scene.model import Place, Region, SceneGraph, SceneObject

FORMAT = "sgplan-scene/1"


MAX_COORD = 1e7  # metres (|value|): larger numbers are bad input, not geometry GEOS can handle


def _num(v: Any, what: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise SceneError(f"{what}: expected a finite number, got {v!r}")
    if not abs(v) <= MAX_COORD:  # also NaN, inf and integers too large for a float
        raise SceneError(f"{what}: {str(v)[:20]} is out of range (|value| <= {MAX_COORD:g})")
    return float(v)


def _flag(v: Any, what: str) -> bool:
    if not isinstance(v, bool):
        raise SceneError(f"{what}: expected true or false, got {str(v)[:20]}")
    return v


def _point(v: Any, what: str) -> tuple[float, float]:
    if not isinstance(v, (list, tuple)) or len(v) not in (2, 3):
        raise SceneError(f"{what}: expected [x, y], got {v!r}")
    return (_num(v[0], what), _num(v[1], what))


def _footprint(v: Any, oid: str) -> tuple[tuple[float, float], ...] | None:
    if v is None:
        return None
    if not isinstance(v, (list, tuple)):
        raise SceneError(f"object {oid!r} footprint: expected [[x, y], ...], got {v!r}")
    return tuple(_point(c, f"object {oid!r} footprint") for c in v)


def _z_range(v: Any, oid: str) -> tuple[float, float] | None:
    if v is None:
        return None
    if not isinstance(v, (list, tuple)) or len(v) != 2:
        raise SceneError(f"object {oid!r} z_range: expected [zmin, zmax], got {v!r}")
    return (_num(v[0], f"object {oid!r} z_range"), _num(v[1], f"object {oid!r} z_range"))


def _object(o: dict[str, Any]) -> SceneObject:
    oid = str(o["id"])
    pos = o["position"]
    if not isinstance(pos, (list, tuple)) or len(pos) not in (2, 3):
        raise SceneError(f"object {oid!r}: position must be [x, y] or [x, y, z]")
    xyz = tuple(_num(c, f"object {oid!r} position") for c in pos)
    if len(xyz) == 2:
        xyz = (*xyz, 0.0)
    return SceneObject(
        id=oid,
        label=str(o.get("label", "")),
        position=xyz,  # type: ignore[arg-type]
        radius=_num(o.get("radius", 0.0), f"object {oid!r} radius"),
        place=None if o.get("place") is None else str(o["place"]),
        footprint=_footprint(o.get("footprint"), oid),
        z_range=_z_range(o.get("z_range"), oid),
    )


def _place(p: dict[str, Any], polygon: Polygon | None = None) -> Place:
    """One place; its polygon is read vertex by vertex unless it was built (and checked) already."""
    pid = str(p["id"])
    if polygon is None:
        ring = [_point(c, f"place {pid!r} polygon") for c in p["polygon"]]
        if len(ring) < 3:
            raise SceneError(f"place {pid!r} polygon has fewer than 3 vertices")
        holes = [[_point(c, f"place {pid!r} hole") for c in h] for h in p.get("holes", [])]
        polygon = Polygon(ring, holes)
    trav = p.get("traversable", True)
    if type(trav) is not bool:  # the message only when it is needed: 70,000 places
        _flag(trav, f"place {pid!r} traversable")
    region = p.get("region")
    return Place(id=pid, polygon=polygon, terrain=str(p.get("terrain", "floor")), traversable=trav,
                 region=None if region is None else str(region))


def read_place(p: Any) -> Place:
    """One place record of `sgplan-scene/1` (a session's change), read vertex by vertex."""
    return _record(p, _place)


def read_object(o: Any) -> SceneObject:
    """One object record of `sgplan-scene/1`."""
    return _record(o, _object)


def read_region(r: Any) -> Region:
    """One region record of `sgplan-scene/1`."""
    return _record(r, lambda r: Region(id=str(r["id"]), label=str(r.get("label", ""))))


def _record(item: Any, read: Any) -> Any:
    """`read(item)`, its KeyError and TypeError turned into a SceneError naming the record."""
    if not isinstance(item, dict):
        raise SceneError(f"expected a record (a JSON object), got {str(item)[:40]}")
    try:
        return read(item)
    except KeyError as e:
        raise SceneError(f"record {str(item.get('id', '?'))[:40]!r}: missing field {e.args[0]!r}") from None
    except (TypeError, ValueError) as e:
        raise SceneError(f"record {str(item.get('id', '?'))[:40]!r}: malformed ({e})") from None


def _places(items: Any, consume: bool = False) -> list[Place]:
    polygons = _plain_polygons(items, consume)
    if polygons is None:  # something unusual: the vertex-by-vertex reading names it
        return [_place(p) for p in items]
    places = _plain_places(items, polygons)
    if places is None:  # a missing id or a bad flag: the place-by-place reading names it
        return [_place(p, g) for p, g in zip(items, polygons)]
    return places


def _plain_places(items: list[dict[str, Any]], polygons: list[Polygon]) -> list[Place] | None:
    """The places field by field over all items (not a call of `_place` per place); None when
    an id is missing or a flag is not a boolean."""
    trav = [p.get("traversable", True) for p in items]
    if not all(map(operator.contains, items, repeat("id"))) or set(map(type, trav)) - {bool}:
        return None
    ids = [str(p["id"]) for p in items]
    # One string per kind of terrain, not one per place.
    terrain = list(map(sys.intern, [str(p.get("terrain", "floor")) for p in items]))
    region = [None if (r := p.get("region")) is None else str(r) for p in items]
    return list(map(Place, ids, polygons, terrain, trav, region))


def _plain_polygons(items: Any, consume: bool = False) -> list[Polygon] | None:
    """The polygons of places without holes whose vertices are all [x, y] pairs of numbers in
    range, built in one vectorised call (not checked vertex by vertex in Python); None when any
    place is not like that. `consume`: drop each item's vertex list once its numbers are in the
    array (they are most of a parsed file, reused by what the scene builds next)."""
    # The checks map C functions over the items: generator expressions cost more than the parse.
    if type(items) is not list or set(map(type, items)) - {dict} or any(map(operator.contains, items, repeat("holes"))):
        return None
    rings = [p.get("polygon") for p in items]
    if set(map(type, rings)) - {list} or min(map(len, rings), default=3) < 3:
        return None
    verts = list(chain.from_iterable(rings))
    if set(map(type, verts)) != {list} or set(map(len, verts)) != {2}:
        return None
    nums = list(chain.from_iterable(verts))
    if not set(map(type, nums)) <= {float, int}:  # bool is neither
        return None
    xy = np.array(nums, dtype=float).reshape(-1, 2)
    if not bool((np.abs(xy) <= MAX_COORD).all()):
        return None
    counts = np.fromiter(map(len, rings), dtype=np.int64, count=len(rings))
    if consume:
        del rings, verts, nums
        for p in items:
            del p["polygon"]
    return shapely.polygons(shapely.linearrings(xy, indices=np.repeat(np.arange(len(counts)), counts))).tolist()


def _edges(items: Any, ids: Mapping[str, str]) -> list[tuple[str, str]]:
    """The edges as pairs of id strings; a list of two-item lists (what files hold) is read
    without a Python step per edge, anything else edge by edge. An end that names a place is that
    place's own id string (`ids`), not a parsed copy."""
    if type(items) is list and not set(map(type, items)) - {list} and set(map(len, items)) <= {2}:
        a, b = (list(map(str, map(operator.itemgetter(k), items))) for k in (0, 1))
        return list(zip(map(ids.get, a, a), map(ids.get, b, b)))
    edges = []
    for e in items:
        if not isinstance(e, (list, tuple)) or len(e) != 2:
            raise SceneError(f"edge {e!r}: expected a pair of place ids")
        edges.append((str(e[0]), str(e[1])))
    return edges


def scene_from_dict(data: dict[str, Any], *, consume: bool = False) -> SceneGraph:
    """Build a SceneGraph from parsed `sgplan-scene/1` JSON; raises SceneError on bad content.
    `consume`: the places' vertex lists may be dropped from `data` as they are read."""
    if data.get("format") != FORMAT:
        raise SceneError(f"not a {FORMAT} document (format={data.get('format')!r})")
    try:
        places = _places(data.get("places", []), consume)
        edges = _edges(data.get("edges", []), {p.id: p.id for p in places})
        objects = [_object(o) for o in data.get("objects", [])]
        regions = [Region(id=str(r["id"]), label=str(r.get("label", ""))) for r in data.get("regions", [])]
    except KeyError as e:
        raise SceneError(f"missing field {e.args[0]!r}") from None
    except (TypeError, ValueError) as e:
        raise SceneError(f"malformed entry ({e})") from None
    meta = data.get("metadata", {})
    return SceneGraph(
        name=str(data.get("name", "scene")),
        places=tuple(places),
        edges=tuple(edges),
        objects=tuple(objects),
        regions=tuple(regions),
        metadata=tuple(sorted((str(k), str(v)) for k, v in meta.items())) if isinstance(meta, dict) else (),
    )


def _r(v: float) -> float:
    # Six decimals (micrometres) keep files small and byte-for-byte reproducible.
    x = round(float(v), 6)
    return 0.0 if x == 0 else x


def _object_dict(o: SceneObject) -> dict[str, Any]:
    out: dict[str, Any] = {"id": o.id, "label": o.label, "position": [_r(c) for c in o.position], "radius": _r(o.radius), "place": o.place}
    if o.footprint is not None:  # optional keys: files without them round-trip unchanged
        out["footprint"] = [[_r(x), _r(y)] for x, y in o.footprint]
    if o.z_range is not None:
        out["z_range"] = [_r(z) for z in o.z_range]
    return out


def _rounded(a: np.ndarray) -> np.ndarray:
    """`_r` of every element, bit for bit: scaled, `rint` and scaled back, the nearest float to
    the same multiple of 1e-6 that `round` picks, unless the scaled value lies within a few ulps
    of a half (where the scaling's own rounding could tip it): those go through `_r` itself."""
    scaled = a * 1e6
    out = np.rint(scaled) / 1e6 + 0.0  # + 0.0 turns -0.0 into 0.0, as `_r` does
    near_half = np.abs(scaled - np.floor(scaled) - 0.5) <= 4 * np.spacing(np.abs(scaled))
    for k in np.flatnonzero(near_half).tolist():
        out.flat[k] = _r(a.flat[k])
    return out


def _exteriors(polygons: np.ndarray) -> list[list[list[float]]]:
    """Each polygon's exterior ring without its closing vertex, every coordinate `_r`-rounded."""
    rings = shapely.get_exterior_ring(polygons)
    xy = _rounded(shapely.get_coordinates(rings)).tolist()
    out, k = [], 0
    for n in shapely.get_num_coordinates(rings).tolist():
        out.append(xy[k:k + n - 1])
        k += n
    return out


def scene_to_dict(scene: SceneGraph) -> dict[str, Any]:
    places = []
    for p, ring in zip(scene.places, _exteriors(scene.polygons)):
        entry: dict[str, Any] = {"id": p.id, "polygon": ring, "terrain": p.terrain, "traversable": p.traversable, "region": p.region}
        if p.polygon.interiors:
            entry["holes"] = [[[_r(x), _r(y)] for x, y in list(h.coords)[:-1]] for h in p.polygon.interiors]
        places.append(entry)
    out: dict[str, Any] = {
        "format": FORMAT,
        "name": scene.name,
        "places": places,
        "edges": [[a, b] for a, b in scene.edges],
        "objects": [_object_dict(o) for o in scene.objects],
        "regions": [{"id": r.id, "label": r.label} for r in scene.regions],
    }
    if scene.metadata:
        out["metadata"] = dict(scene.metadata)
    return out


def scene_bytes(scene: SceneGraph) -> bytes:
    """The sgplan-scene/1 file's contents (compact UTF-8 JSON, one final newline)."""
    return (json.dumps(scene_to_dict(scene), separators=(",", ":")) + "\n").encode("utf-8")


def write_scene(scene: SceneGraph, path: str | Path) -> None:
    """Write atomically: a crash never leaves a half-written scene behind."""
    from sgplan.io import atomic_write_bytes

    atomic_write_bytes(path, scene_bytes(scene))
