"""Scene ids -> PDDL names: valid, distinct and reversible by construction.

A name is a kind prefix, '-', then the id escaped character by character:
  'A'-'Z' -> 'a'-'z' (ids are mostly upper case: P12 -> p-p12)
  'a'-'z' -> '_' + the letter (so 'P1' and 'p1' stay distinct in case-insensitive PDDL)
  '0'-'9' -> itself
  anything else -> '-' + hex code point + '-' (spaces, parentheses, semicolons, unicode)
The result matches [a-z][a-z0-9_-]*, so a label can never change the meaning of a PDDL file,
and `decode` recovers (kind, id) from the name alone; SymbolMap records the same mapping.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

from sgplan.errors import InputError

# kind -> prefix; prefixes are distinct and none contains '-', so the first '-' ends it
PREFIX = {"place": "p", "object": "o", "pose": "q", "inspect-pose": "qi", "grasp-pose": "qg", "put-pose": "qp"}
_KIND = {v: k for k, v in PREFIX.items()}
START_POSE = "q0"  # no '-': cannot collide with any escaped name
NAME_RE = re.compile(r"[a-z][a-z0-9_-]*")


def escape(text: str) -> str:
    out: list[str] = []
    for c in text:
        if "A" <= c <= "Z":
            out.append(c.lower())
        elif "a" <= c <= "z":
            out.append("_" + c)
        elif "0" <= c <= "9":
            out.append(c)
        else:
            out.append(f"-{ord(c):x}-")
    return "".join(out)


def unescape(text: str) -> str:
    out: list[str] = []
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if c == "_":
            if i + 1 >= n or not ("a" <= text[i + 1] <= "z"):
                raise ValueError(f"bad escape at {i} in {text!r}")
            out.append(text[i + 1])
            i += 2
        elif c == "-":
            j = text.find("-", i + 1)
            if j < 0 or j == i + 1:
                raise ValueError(f"bad escape at {i} in {text!r}")
            out.append(chr(int(text[i + 1 : j], 16)))
            i = j + 1
        elif "a" <= c <= "z":
            out.append(c.upper())
            i += 1
        elif "0" <= c <= "9":
            out.append(c)
            i += 1
        else:
            raise ValueError(f"bad character {c!r} in {text!r}")
    return "".join(out)


def pddl_name(kind: str, scene_id: str) -> str:
    """The PDDL name of scene id `scene_id` of `kind` (a key of PREFIX)."""
    return f"{PREFIX[kind]}-{escape(scene_id)}"


def decode(name: str) -> tuple[str, str]:
    """(kind, scene id) of a name made by pddl_name; PDDL is case-insensitive, so is this."""
    low = name.lower()
    prefix, sep, rest = low.partition("-")
    if not sep or prefix not in _KIND:
        raise InputError(f"{name!r} is not an sgplan PDDL name")
    try:
        return _KIND[prefix], unescape(rest)
    except ValueError:
        raise InputError(f"{name!r} is not an sgplan PDDL name") from None


@dataclass(frozen=True)
class SymbolMap:
    """PDDL name <-> (kind, scene id) for every symbol of one compiled task."""

    entries: Mapping[str, tuple[str, str]] = field(default_factory=lambda: MappingProxyType({}))

    def __post_init__(self) -> None:
        object.__setattr__(self, "entries", MappingProxyType(dict(self.entries)))
        object.__setattr__(self, "_reverse", {v: k for k, v in self.entries.items()})

    @classmethod
    def of(cls, items: Iterable[tuple[str, str]]) -> SymbolMap:
        """Map every (kind, scene id) in `items` with pddl_name."""
        return cls({pddl_name(k, i): (k, i) for k, i in items})

    def name(self, kind: str, scene_id: str) -> str:
        try:
            return self._reverse[(kind, scene_id)]  # type: ignore[attr-defined]
        except KeyError:
            raise InputError(f"{kind} {scene_id!r} is not in the compiled task") from None

    def lookup(self, name: str) -> tuple[str, str]:
        try:
            return self.entries[name.lower()]
        except KeyError:
            raise InputError(f"PDDL name {name!r} is not in the compiled task") from None

    def scene_id(self, name: str, kind: str | None = None) -> str:
        """The scene id behind `name`; with `kind`, also check it is of that kind."""
        k, i = self.lookup(name)
        if kind is not None and k != kind:
            raise InputError(f"PDDL name {name!r} is a {k}, not a {kind}")
        return i

    def __contains__(self, name: object) -> bool:
        return isinstance(name, str) and name.lower() in self.entries

    def __len__(self) -> int:
        return len(self.entries)

    def to_json(self) -> dict[str, Any]:
        return {n: [k, i] for n, (k, i) in self.entries.items()}

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> SymbolMap:
        return cls({str(n): (str(v[0]), str(v[1])) for n, v in data.items()})
