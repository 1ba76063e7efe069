"""A real browser for the interactive view's tests: Debian's headless chromium driven by selenium
through chromedriver, the network switched off (DevTools' offline emulation), the page's Bokeh
views found by their model names, and mouse and keys sent as DevTools input events, as a
person's would be."""

from __future__ import annotations

import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

# Helpers the page gets: every Bokeh view (they live in shadow roots), a view by model name,
# and a model's screen position.
_HELPERS = """
window.sg_walk = (v, out) => { out.push(v); for (const c of (v.child_views || [])) sg_walk(c, out); return out; };
window.sg_view = (name) => Bokeh.index.roots.flatMap(r => sg_walk(r, [])).find(v => v.model && v.model.name === name);
window.sg_model = (name) => Bokeh.documents[0].get_model_by_name(name);
window.sg_screen = (x, y) => {
  const pv = sg_view('map'), r = pv.canvas_view.el.getBoundingClientRect();
  return [r.left + pv.frame.x_scale.compute(x), r.top + pv.frame.y_scale.compute(y)];
};
"""
# Resolves once Bokeh has built its views and two frames have been drawn: the first paint,
# as milliseconds since the navigation started.
_PAINTED = """
const done = arguments[arguments.length - 1];
(function tick() {
  if (window.Bokeh && Bokeh.index && Bokeh.index.roots && Bokeh.index.roots.length)
    requestAnimationFrame(() => requestAnimationFrame(() => done(performance.now())));
  else setTimeout(tick, 10);
})();
"""


def executables() -> tuple[str, str]:
    """chromium and chromedriver (.ci/run installs them; missing is a failure, not a skip)."""
    found = shutil.which("chromium"), shutil.which("chromedriver")
    assert all(found), "the browser tests need Debian's chromium and chromium-driver (apt-get install chromium chromium-driver)"
    return found  # type: ignore[return-value]


@contextmanager
def chromium(width: int = 1500, height: int = 1100) -> Iterator[Any]:
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    binary, driver = executables()
    opts = Options()
    opts.binary_location = binary
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", f"--window-size={width},{height}"):
        opts.add_argument(a)
    d = webdriver.Chrome(service=Service(driver), options=opts)
    try:
        d.set_script_timeout(120)
        d.execute_cdp_cmd("Network.enable", {})
        d.execute_cdp_cmd("Network.emulateNetworkConditions",
                          {"offline": True, "latency": 0, "downloadThroughput": 0, "uploadThroughput": 0})
        yield d
    finally:
        d.quit()


def open_view(d: Any, path: Path) -> float:
    """Open the file; return its first paint in seconds since the navigation started."""
    d.get(path.resolve().as_uri())
    painted = d.execute_async_script(_PAINTED)
    d.execute_script(_HELPERS)
    return painted / 1000.0


def fetched(d: Any) -> list[str]:
    """Every resource the page asked for beyond its own file."""
    return d.execute_script("return performance.getEntriesByType('resource').map(e => e.name)")


def move_mouse(d: Any, x: float, y: float) -> None:
    d.execute_cdp_cmd("Input.dispatchMouseEvent", {"type": "mouseMoved", "x": x, "y": y})


def click(d: Any, x: float, y: float) -> None:
    for kind in ("mouseMoved", "mousePressed", "mouseReleased"):
        d.execute_cdp_cmd("Input.dispatchMouseEvent", {"type": kind, "x": x, "y": y, "button": "left", "clickCount": 1})


def type_text(d: Any, text: str) -> None:
    """Type into the focused element, then Enter."""
    d.execute_cdp_cmd("Input.insertText", {"text": text})
    for kind in ("keyDown", "keyUp"):
        d.execute_cdp_cmd("Input.dispatchKeyEvent", {"type": kind, "key": "Enter", "code": "Enter", "text": "\r",
                                                     "windowsVirtualKeyCode": 13, "nativeVirtualKeyCode": 13})


def element_centre(d: Any, view: str, selector: str, index: int = 0) -> tuple[float, float]:
    """The centre on screen of the index-th `selector` in the shadow root of view `view`."""
    box = d.execute_script(
        "const e = sg_view(arguments[0]).shadow_el.querySelectorAll(arguments[1])[arguments[2]];"
        "const r = e.getBoundingClientRect(); return [r.left + r.width / 2, r.top + r.height / 2];",
        view, selector, index)
    return box[0], box[1]


def tooltips(d: Any) -> list[tuple[str, dict]]:
    """(text, screen box) of each Bokeh tooltip shown."""
    return d.execute_script("""
function deep(root, out) {
  for (const e of root.querySelectorAll('*')) {
    if (e.shadowRoot) deep(e.shadowRoot, out);
    if (e.classList && e.classList.contains('bk-tooltip-content')) out.push(e);
  }
  return out;
}
return deep(document, []).map(e => [e.textContent, e.getBoundingClientRect().toJSON()]);
""")


def pixel(png: bytes, x: float, y: float) -> tuple[int, int, int]:
    """The RGB colour of a screenshot at CSS pixel (x, y) (device scale 1)."""
    import io

    import matplotlib.image

    img = matplotlib.image.imread(io.BytesIO(png), format="png")
    r, g, b = (int(round(v * 255)) for v in img[int(y), int(x), :3])
    return r, g, b
