"""Scene graphs: the immutable model, its loaders and the map generators."""

from sgplan.scene.model import Place, Region, SceneGraph, SceneObject

__all__ = ["Place", "Region", "SceneGraph", "SceneObject"]
