"""The documentation keeps up with the code: every module has its line in the module map, and
every page the README links to exists."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ARCHITECTURE = ROOT / "docs" / "architecture.md"


def _modules() -> list[str]:
    return sorted(str(p.relative_to(ROOT)) for p in (ROOT / "sgplan").rglob("*.py"))


def test_every_module_of_the_package_has_a_line_in_the_module_map() -> None:
    listed = set(re.findall(r"^- `(sgplan/[\w/]+\.py)`: \S", ARCHITECTURE.read_text(), flags=re.M))
    missing = [m for m in _modules() if m not in listed]
    assert missing == [], f"add a line for each to {ARCHITECTURE.relative_to(ROOT)}: {missing}"


def test_the_module_map_names_no_module_that_is_gone() -> None:
    listed = set(re.findall(r"^- `(sgplan/[\w/]+\.py)`:", ARCHITECTURE.read_text(), flags=re.M))
    assert sorted(listed - set(_modules())) == []


def test_the_readme_and_the_docs_link_only_to_files_that_exist() -> None:
    broken = []
    for page in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        for target in re.findall(r"\]\(([^)\s]+)\)", page.read_text()):
            path = target.split("#")[0]
            if "://" not in target and path and not (page.parent / path).exists():
                broken.append(f"{page.relative_to(ROOT)}: {target}")
    assert broken == []


def test_the_readme_stays_short() -> None:
    assert len((ROOT / "README.md").read_text().splitlines()) <= 200
