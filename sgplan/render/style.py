"""Colours and legend words shared by the still pictures and the interactive view."""

from __future__ import annotations

import itertools
import zlib
from collections.abc import Iterable

# Terrain -> fill colour; other terrains get a colour of _PALETTE that no other terrain of the
# scene has (terrain_colours), so two terrains never look alike.
TERRAIN_COLOURS = {
    "road": "#b9b9b9",
    "street": "#b9b9b9",
    "sidewalk": "#ddd6c8",
    "crosswalk": "#eeeeee",
    "floor": "#e8dcc4",
    "ground": "#d8cfb8",
    "grass": "#a9d18e",
    "park": "#a9d18e",
    "dirt": "#c9a97a",
    "sand": "#e8d79b",
    "water": "#8ec1e8",
    "building": "#5f5f6e",
    "wall": "#5f5f6e",
    "obstacle": "#5f5f6e",
}
_PALETTE = ("#8dd3c7", "#ffffb3", "#bebada", "#fb8072", "#80b1d3", "#fdb462", "#b3de69", "#fccde5", "#bc80bd", "#ccebc5")
_MORE = ("#66c2a5", "#e5c494", "#a6d854", "#ffd92f", "#b3b3b3", "#8da0cb")  # when two names pick one colour
_BLOCKED = ("#4a4a55", "#6b4a55", "#4a5a6b", "#3a3a3a", "#5a4a3a")
BLOCKED = _BLOCKED[0]

# Explanation kind -> colour of what it marks: cut places, covering objects, the failing move.
EXPLAIN_COLOURS = {"cut": "#e0005a", "covered": "#ff00c8", "no_pose": "#ff00c8", "blocked": "#00b4d8",
                   "unsolvable_task": "#6a00f4", "timeout": "#8a8a00", "violated": "#b00000"}
# Explanation kind -> legend words for (the places it blames, the places it is about, its objects).
EXPLAIN_LABELS = {
    "cut": ("cut: avoided places", "cut: goal place", "cut: objects"),
    "covered": ("covered goal place", "covered: the place", "covered: by objects"),
    "no_pose": ("no free pose in", "no pose: the place", "no pose: objects"),
    "blocked": ("blocked: free space ends", "blocked: move ends", "blocked: objects"),
    "unsolvable_task": ("unsolvable task: places", "unsolvable task: places", "unsolvable task: objects"),
    "timeout": ("timed out on: places", "timed out on: places", "timed out on: objects"),
    "violated": ("violated: avoided place already visited", "violated: places", "violated: objects"),
}

GOAL_COLOUR = "#007a3d"  # what the goal names: green, apart from the explanation's magentas
AVOID_COLOUR = "#6b6b6b"
LABEL_COLOUR = "#111111"


def terrain_colour(terrain: str, traversable: bool) -> str:
    """A terrain's own colour (known terrains), else one from its name (stable, may repeat)."""
    c = TERRAIN_COLOURS.get(terrain.lower())
    if c is not None:
        return c
    if not traversable:
        return BLOCKED
    return _PALETTE[zlib.crc32(terrain.encode()) % len(_PALETTE)]


def terrain_colours(kinds: Iterable[tuple[str, bool]]) -> dict[tuple[str, bool], str]:
    """One distinct colour per (terrain, traversable) of a scene: known terrains first keep their
    own, then the others, in name order, take theirs if still free, else the next free one."""
    kinds = sorted(set(kinds), key=lambda k: (k[0].lower() not in TERRAIN_COLOURS, k[0], not k[1]))
    out: dict[tuple[str, bool], str] = {}
    for terrain, traversable in kinds:
        wanted = terrain_colour(terrain, traversable)
        pool = (*_PALETTE, *_MORE) if traversable else _BLOCKED
        if wanted in out.values():
            start = pool.index(wanted) if wanted in pool else 0
            wanted = next(c for c in itertools.chain(pool[start:], pool[:start], _more(traversable)) if c not in out.values())
        out[(terrain, traversable)] = wanted
    return out


def _more(traversable: bool) -> Iterable[str]:
    """Colours beyond the palettes, for scenes with many terrains: hues a golden angle apart,
    light for the ground, dark for what blocks (never ending, so every terrain gets one)."""
    import colorsys

    for k in itertools.count():
        r, g, b = colorsys.hsv_to_rgb((k * 0.618034) % 1.0, 0.45 if traversable else 0.5,
                                      0.9 - 0.1 * (k // 16 % 4) if traversable else 0.45 - 0.05 * (k // 16 % 4))
        yield f"#{round(r * 255):02x}{round(g * 255):02x}{round(b * 255):02x}"
