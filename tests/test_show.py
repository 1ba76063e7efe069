"""`sgplan show` and sgplan.render: real PNGs for scenes, problems and plans; no file on bad input."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib.image
import pytest
from click.testing import CliRunner

from sgplan.cli import cli
from sgplan.plan import write_plan
from sgplan.problem import problem_to_dict
from sgplan.render import render
from sgplan.scene.native import scene_from_dict, write_scene

from test_verify import GOAL_C, GOOD, SCENE, problem

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _check_png(path: Path, min_px: int = 300) -> None:
    assert path.read_bytes()[:8] == PNG_MAGIC
    img = matplotlib.image.imread(path)
    assert img.shape[0] >= min_px and img.shape[1] >= min_px
    assert img.std() > 0.01  # not a blank canvas


@pytest.fixture()
def files(tmp_path: Path):
    scene = scene_from_dict(SCENE)
    write_scene(scene, tmp_path / "s.scene.json")
    prob = problem(scene, GOAL_C)
    object.__setattr__(prob, "scene_path", tmp_path / "s.scene.json")
    (tmp_path / "p.json").write_text(json.dumps(problem_to_dict(prob, tmp_path)))
    write_plan(GOOD, tmp_path / "good.plan.json")
    return tmp_path


def test_show_scene(files):
    out = files / "scene.png"
    r = CliRunner().invoke(cli, ["show", str(files / "s.scene.json"), "-o", str(out)])
    assert r.exit_code == 0, r.output
    _check_png(out)


def test_show_problem_with_plan_differs_from_scene(files):
    a, b = files / "a.png", files / "b.png"
    assert CliRunner().invoke(cli, ["show", str(files / "p.json"), "-o", str(a)]).exit_code == 0
    r = CliRunner().invoke(cli, ["show", str(files / "p.json"), "-o", str(b), "--plan", str(files / "good.plan.json")])
    assert r.exit_code == 0, r.output
    _check_png(b)
    ia, ib = matplotlib.image.imread(a), matplotlib.image.imread(b)
    assert ia.shape != ib.shape or abs(ia - ib).sum() > 100  # the trajectory and tint are drawn


def test_render_api_with_highlights(files):
    scene = scene_from_dict(SCENE)
    (files / "sub").mkdir()  # a writer makes no directory: a missing one is bad input (test_cli_messages)
    out = files / "sub" / "r.png"
    render(scene, out, problem=problem(scene, GOAL_C), plan=GOOD, highlight_places=("A", "C"),
           place_path=("A", "B", "C"), title="t")
    _check_png(out)
    assert [p.name for p in out.parent.iterdir()] == ["r.png"]  # no temp file left


@pytest.mark.parametrize("which", ["missing", "malformed", "bad-plan"])
def test_show_bad_input_exit_2_no_png(files, which):
    out = files / "x.png"
    args = ["show", str(files / "p.json"), "-o", str(out)]
    if which == "missing":
        args[1] = str(files / "nope.json")
    elif which == "malformed":
        (files / "m.json").write_text('{"format": "sgplan-scene/1", "places": [{"id": 1}]}')
        args[1] = str(files / "m.json")
    else:
        (files / "bad.plan.json").write_text('{"format": "sgplan-plan/1", "status": "maybe"}')
        args += ["--plan", str(files / "bad.plan.json")]
    r = CliRunner().invoke(cli, args)
    assert r.exit_code == 2, r.output
    assert "Traceback" not in r.output and len(r.output.strip().splitlines()) == 1
    assert not out.exists()
    assert not any(p.suffix == ".tmp" for p in files.iterdir())
