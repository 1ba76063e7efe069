"""Pick the loader for a scene file by its content, and prefix every error with the file name."""

from __future__ import annotations

import json
import tempfile
from collections.abc import Collection
from pathlib import Path
from typing import Any

from sgplan.errors import SceneError
from sgplan.io import check_input_file, is_stdio, read_json
from sgplan.scene.model import SceneGraph
from sgplan.scene.native import FORMAT, scene_from_dict


def is_hydra_document(data: object) -> bool:
    """Spark-DSG JSON: a node-link document with `nodes` and `edges` (and layer ids or keys)."""
    return isinstance(data, dict) and "nodes" in data and "edges" in data and (
        "layer_ids" in data or "layer_keys" in data or "SPARK_DSG_header" in data
    )


def load_scene(path: str | Path, traversable: Collection[str] | None = None, data: Any = None) -> SceneGraph:
    """Load any supported scene file: `sgplan-scene/1` JSON, or Hydra / Spark-DSG JSON or binary
    (`-` reads JSON from standard input; `data`, if given, is the file's already parsed JSON,
    which the loading consumes: its places' vertex lists are dropped as they are read).

    `traversable` names the terrain classes the robot may drive on (Hydra files only; the
    native format stores the flag per place).
    """
    return _load_scene(Path(path), traversable, data)


def _load_scene(path: Path, traversable: Collection[str] | None, data: Any) -> SceneGraph:
    if path.suffix == ".sparkdsg":
        check_input_file(path, SceneError)
        return _prefixed(path, lambda: _hydra_from_file(path, traversable))
    if data is None:
        data = read_json(path, SceneError)
    if isinstance(data, dict) and data.get("format") == FORMAT:
        return _prefixed(path, lambda: scene_from_dict(data, consume=True))
    if is_hydra_document(data):
        if is_stdio(path):
            return _prefixed(path, lambda: _hydra_from_stdin(data, traversable))
        return _prefixed(path, lambda: _hydra_from_file(path, traversable))
    if isinstance(data, dict) and "format" in data:
        raise SceneError(f"{path}: unsupported format {data['format']!r} (expected {FORMAT!r} or Hydra JSON)")
    raise SceneError(f"{path}: neither an {FORMAT} scene nor a Hydra / Spark-DSG scene graph")


def _hydra_from_file(path: Path, traversable: Collection[str] | None) -> SceneGraph:
    from sgplan.scene.hydra import load_hydra  # imported (with spark_dsg) only for Hydra files

    return load_hydra(path, traversable=traversable)


def _hydra_from_stdin(data: Any, traversable: Collection[str] | None) -> SceneGraph:
    """spark_dsg reads only files: hand it the document through a temporary one."""
    with tempfile.TemporaryDirectory(prefix="sgplan-stdin-") as d:
        tmp = Path(d) / "stdin.json"
        tmp.write_text(json.dumps(data), encoding="utf-8")
        return _hydra_from_file(tmp, traversable)


def _prefixed(path: Path, fn):  # type: ignore[no-untyped-def]
    try:
        return fn()
    except SceneError as e:
        msg = str(e)
        if msg.startswith(str(path)):
            raise
        raise SceneError(f"{path}: {msg}") from None


__all__ = ["load_scene", "is_hydra_document"]
