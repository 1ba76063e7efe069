"""Scene graphs: the immutable model, its loaders and the map generators.

The model's names are looked up on first use, so that importing a submodule (the generators'
list of kinds for `sgplan generate --help`) does not import the model, numpy and shapely."""

from __future__ import annotations

from typing import Any

__all__ = ["Place", "Region", "SceneGraph", "SceneObject"]


def __getattr__(name: str) -> Any:
    if name in __all__:
        from sgplan.scene import model

        return getattr(model, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
