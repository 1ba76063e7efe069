"""The action table and the real domain files agree: the same actions, arities and parameter types."""

from __future__ import annotations

from pathlib import Path

import pytest

from sgplan.compile.actions import ACTIONS, ActionSpec, domain_file, spec_of
from sgplan.errors import InputError
from sgplan.task.sexpr import SExpr, is_list, parse, typed_list

DOMAINS_DIR = Path(__file__).resolve().parents[1] / "domains"


def file_actions(path: Path) -> dict[str, tuple[str, ...]]:
    """Action name (lower case) -> parameter types, read from the PDDL file."""
    define = parse(path.read_text(encoding="utf-8"), str(path))
    out: dict[str, tuple[str, ...]] = {}
    for section in define[2:]:  # type: ignore[index]
        if not is_list(section, ":action"):
            continue
        items: list[SExpr] = list(section)  # type: ignore[arg-type]
        params = items[items.index(":parameters") + 1]
        out[str(items[1]).lower()] = tuple(str(t) for _v, t in typed_list(params))  # type: ignore[arg-type]
    return out


def disagreements(path: Path, key: tuple[str, str]) -> list[str]:
    """How the domain file at `path` and the description of `key` differ (empty: they agree)."""
    in_file = file_actions(path)
    described = {a.name.lower(): a.params for a in ACTIONS[key]}
    out = [f"{n} only in the file" for n in sorted(set(in_file) - set(described))]
    out += [f"{n} only in the description" for n in sorted(set(described) - set(in_file))]
    out += [
        f"{n}: {in_file[n]} in the file, {t} described"
        for n, t in described.items()
        if n in in_file and in_file[n] != t
    ]
    return out


def test_every_domain_file_is_described() -> None:
    described = {domain_file(d, e) for d, e in ACTIONS}
    on_disk = {p.name for p in DOMAINS_DIR.glob("*.pddl")}
    assert on_disk == described


@pytest.mark.parametrize("key", sorted(ACTIONS), ids=lambda k: f"{k[0]}-{k[1]}")
def test_description_matches_domain_file(key: tuple[str, str]) -> None:
    assert disagreements(DOMAINS_DIR / domain_file(*key), key) == []


@pytest.mark.parametrize("key", sorted(ACTIONS), ids=lambda k: f"{k[0]}-{k[1]}")
def test_positions_name_arguments_of_the_right_type(key: tuple[str, str]) -> None:
    kinds = {"source": "pose", "target": "pose", "at": "pose", "visits": "place", "place": "place", "object": "obj", "object_place": "place"}
    for a in ACTIONS[key]:
        for field, typ in kinds.items():
            pos = getattr(a, field)
            if pos is not None:
                assert a.params[pos] == typ, f"{a.name}.{field} points at a {a.params[pos]}"
        assert a.is_move == (a.source is not None and a.target is not None)


def test_the_check_fails_on_a_disagreeing_file(tmp_path: Path) -> None:
    # the real file with one arity changed and one action renamed
    text = (DOMAINS_DIR / "inspection-relaxed.pddl").read_text(encoding="utf-8")
    text = text.replace(":parameters (?o - obj ?q - pose)", ":parameters (?o - obj)")
    text = text.replace("(:action reportHome", "(:action reportBase")
    bad = tmp_path / "bad.pddl"
    bad.write_text(text, encoding="utf-8")
    got = disagreements(bad, ("inspection", "relaxed"))
    assert got == [
        "reportbase only in the file",
        "reporthome only in the description",
        "inspect: ('obj',) in the file, ('obj', 'pose') described",
    ]


def test_lookup_is_case_insensitive_and_rejects_unknown_names() -> None:
    spec = spec_of("MOVERELAXED", "inspection", "relaxed")
    assert isinstance(spec, ActionSpec) and spec.name == "moveRelaxed"
    with pytest.raises(InputError, match="not in the inspection domain"):
        spec_of("fly", "inspection", "relaxed")
