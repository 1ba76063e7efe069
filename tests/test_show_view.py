"""`sgplan show FILE -o view.html`: the interactive view, opened from its file in a real browser
(headless chromium) with the network off. A place's id shows on hover at its position,
switching a layer off hides it, finding an id centres it; on a large scene the overview is one
picture and the detail waits until zoomed in."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

import browser

REPO = Path(__file__).resolve().parents[1]
CITY = REPO / "problems" / "city.problem.json"


def _view(src: Path, out: Path, *extra: str) -> Path:
    run = subprocess.run([sys.executable, "-m", "sgplan.cli", "show", str(src), "-o", str(out), *extra],
                         capture_output=True, text=True, timeout=600, cwd=REPO)
    assert run.returncode == 0, run.stderr
    return out


@pytest.fixture(scope="module")
def city_view(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _view(CITY, tmp_path_factory.mktemp("view") / "city.html")


def test_the_view_is_one_file_that_fetches_nothing(city_view: Path) -> None:
    html = city_view.read_text()
    assert "<script src=" not in html and "<link " not in html  # Bokeh's JavaScript is inline
    with browser.chromium() as d:
        browser.open_view(d, city_view)
        assert browser.fetched(d) == []
        assert d.execute_script("return sg_model('map').title.text").startswith("city")


def test_hovering_a_place_shows_its_id_at_its_position(city_view: Path) -> None:
    _, prob = _city()
    place = prob.scene.place("P8301")
    with browser.chromium() as d:
        browser.open_view(d, city_view)
        x, y = d.execute_script("return sg_screen(arguments[0], arguments[1])", *place.centroid)
        browser.move_mouse(d, x, y)
        d.implicitly_wait(0)
        tips = _wait(lambda: browser.tooltips(d))
        (text, box) = next((t, b) for t, b in tips if "place: P8301" in t)
        assert f"terrain: {place.terrain}" in text and f"region: {place.region}" in text
        assert box["left"] - 40 <= x <= box["right"] + 40 and box["top"] - 40 <= y <= box["bottom"] + 40


def test_switching_a_layer_off_hides_it(city_view: Path) -> None:
    _, prob = _city()
    with browser.chromium() as d:
        browser.open_view(d, city_view)
        names = d.execute_script("return sg_model('layers').labels")
        assert {"places", "edges", "objects", "hazards", "regions", "goal", "plan"} <= set(names)
        x, y = d.execute_script("return sg_screen(arguments[0], arguments[1])", *prob.scene.place("P100").centroid)
        before = browser.pixel(d.get_screenshot_as_png(), x, y)
        assert before != (255, 255, 255)  # the place's terrain
        browser.click(d, *browser.element_centre(d, "layers", "input", names.index("places")))
        _wait(lambda: not d.execute_script("return sg_model('layers').active.includes(arguments[0])", names.index("places")))
        assert d.execute_script("return sg_model('places').visible") is False
        after = _wait(lambda: (p := browser.pixel(d.get_screenshot_as_png(), x, y)) != before and p)
        assert after == (255, 255, 255)


def test_finding_an_id_centres_it(city_view: Path) -> None:
    _, prob = _city()
    want = prob.scene.place("P15526").centroid
    with browser.chromium() as d:
        browser.open_view(d, city_view)
        browser.click(d, *browser.element_centre(d, "find", "input"))
        browser.type_text(d, "P15526")
        _wait(lambda: "P15526" in d.execute_script("return sg_model('status').text"))
        centre = d.execute_script("const m = sg_model('map'); "
                                  "return [(m.x_range.start + m.x_range.end) / 2, (m.y_range.start + m.y_range.end) / 2]")
        assert centre == pytest.approx(want, abs=0.01)
        browser.click(d, *browser.element_centre(d, "find", "input"))
        d.execute_script("sg_view('find').shadow_el.querySelector('input').select()")
        browser.type_text(d, "no-such-id")
        _wait(lambda: "no place" in d.execute_script("return sg_model('status').text"))


def test_a_plan_and_its_reasons_are_layers(tmp_path: Path) -> None:
    from test_show_pictures import crate_problem, _files  # the crafted cut and covered case
    from sgplan.solve import SolveOptions, solve

    prob = crate_problem()
    plan = solve(prob, SolveOptions(time_limit=30.0)).plan
    problem_file = _files(tmp_path, prob, plan)
    view = _view(problem_file, tmp_path / "why.html", "--plan", str(tmp_path / "plan.json"))
    with browser.chromium() as d:
        browser.open_view(d, view)
        names = d.execute_script("return sg_model('layers').labels")
        assert "reasons" in names and "goal" in names
        legend = d.execute_script("return sg_model('map').right.find(r => r.items).items.map(i => i.label.value)")
        assert "cut: avoided places (3)" in legend and "covered goal place (1)" in legend


def test_a_repair_is_a_layer_with_the_old_route_and_what_changed(tmp_path: Path) -> None:
    # The alley's plan, a crate dropped on its route after two steps, repaired through the CLI:
    # the view of the repaired plan has a "change" layer with the old route and the new object,
    # and switching the layer off hides them.
    def sgplan(*args: str) -> None:
        run = subprocess.run([sys.executable, "-m", "sgplan.cli", *args], capture_output=True, text=True, timeout=300, cwd=tmp_path)
        assert run.returncode == 0, run.stderr

    old_scene = REPO / "problems" / "scenes" / "alley.scene.json"
    scene = json.loads(old_scene.read_text())
    scene["objects"].append({"id": "O9", "label": "crate", "position": [21.5, 5.9, 0.0], "radius": 0.4})
    (tmp_path / "new.scene.json").write_text(json.dumps(scene))
    problem = str(REPO / "problems" / "alley.problem.json")
    sgplan("solve", problem, "-o", "plan.json")
    sgplan("repair", "plan.json", problem, "--done", "2", "--scene", "new.scene.json", "-o", "new.plan.json",
           "--problem-out", "new.problem.json")
    view = _view(tmp_path / "new.problem.json", tmp_path / "repair.html", "--plan", str(tmp_path / "new.plan.json"),
                 "--old-plan", str(tmp_path / "plan.json"), "--old-scene", str(old_scene))
    legend_js = "return sg_model('map').right.find(r => r.items).items.filter(i => i.renderers.some(r => r.visible)).map(i => i.label.value)"
    with browser.chromium() as d:
        browser.open_view(d, view)
        names = d.execute_script("return sg_model('layers').labels")
        assert "change" in names
        legend = d.execute_script(legend_js)
        assert "old route, from step 2" in legend and "objects added (1)" in legend
        browser.click(d, *browser.element_centre(d, "layers", "input", names.index("change")))
        _wait(lambda: "objects added (1)" not in d.execute_script(legend_js))
        assert "old route, from step 2" not in d.execute_script(legend_js)


@pytest.mark.slow
@pytest.mark.parametrize("size", [100, 160])
def test_a_large_kitti_view_paints_a_picture_and_draws_detail_when_zoomed(tmp_path: Path, size: int) -> None:
    scene = tmp_path / f"kitti{size}.json"
    subprocess.run([sys.executable, "-m", "sgplan.cli", "generate", "kitti", "--size", str(size), "-o", str(scene)],
                   check=True, capture_output=True, timeout=600, cwd=REPO)
    view = _view(scene, tmp_path / f"kitti{size}.html")
    with browser.chromium() as d:
        painted = browser.open_view(d, view)
        print(f"kitti {size}: first paint {painted:.2f} s")
        assert d.execute_script("return sg_model('edges').visible") is False  # too small to see at this zoom
        d.execute_script("const m = sg_model('map'); m.x_range.setv({start: 100, end: 200}); m.y_range.setv({start: 100, end: 200})")
        _wait(lambda: d.execute_script("return sg_model('edges').visible"))


def _city():  # type: ignore[no-untyped-def]
    from sgplan.load import load_any

    return load_any(CITY)


def _wait(probe, timeout: float = 20.0):  # type: ignore[no-untyped-def]
    """The first true value of `probe()` within `timeout` seconds (the page draws asynchronously)."""
    import time

    end = time.monotonic() + timeout
    while True:
        got = probe()
        if got or time.monotonic() > end:
            assert got, "the page did not get there in time"
            return got
        time.sleep(0.1)
