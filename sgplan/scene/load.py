"""Pick the loader for a scene file by its content, and prefix every error with the file name."""

from __future__ import annotations

from collections.abc import Collection
from pathlib import Path

from sgplan.errors import SceneError
from sgplan.io import read_json
from sgplan.scene.model import SceneGraph
from sgplan.scene.native import FORMAT, scene_from_dict


def is_hydra_document(data: object) -> bool:
    """Spark-DSG JSON: a node-link document with `nodes` and `edges` (and layer ids or keys)."""
    return isinstance(data, dict) and "nodes" in data and "edges" in data and (
        "layer_ids" in data or "layer_keys" in data or "SPARK_DSG_header" in data
    )


def load_scene(path: str | Path, traversable: Collection[str] | None = None) -> SceneGraph:
    """Load any supported scene file: `sgplan-scene/1` JSON, or Hydra / Spark-DSG JSON or binary.

    `traversable` names the terrain classes the robot may drive on (Hydra files only; the
    native format stores the flag per place).
    """
    from sgplan.scene.hydra import load_hydra  # spark_dsg is imported only when a scene is read

    path = Path(path)
    if path.suffix == ".sparkdsg":
        if not path.is_file():
            raise SceneError(f"{path}: no such file")
        return _prefixed(path, lambda: load_hydra(path, traversable=traversable))
    data = read_json(path, SceneError)
    if isinstance(data, dict) and data.get("format") == FORMAT:
        return _prefixed(path, lambda: scene_from_dict(data))
    if is_hydra_document(data):
        return _prefixed(path, lambda: load_hydra(path, traversable=traversable))
    if isinstance(data, dict) and "format" in data:
        raise SceneError(f"{path}: unsupported format {data['format']!r} (expected {FORMAT!r} or Hydra JSON)")
    raise SceneError(f"{path}: neither an {FORMAT} scene nor a Hydra / Spark-DSG scene graph")


def _prefixed(path: Path, fn):  # type: ignore[no-untyped-def]
    try:
        return fn()
    except SceneError as e:
        msg = str(e)
        if msg.startswith(str(path)):
            raise
        raise SceneError(f"{path}: {msg}") from None


__all__ = ["load_scene", "is_hydra_document"]
