"""Scenes, the second layer: configuration (``config``), layouts (``layout``), the MjSpec build
(``build``), movers, meshes, the UAV body, and one compiled model re-posed per layout (``reuse``).

``Scene`` and ``build_scene`` are re-exported here (``uav_mujoco.scene.build_scene``).
"""

from uav_mujoco.scene.build import Scene, build_scene

__all__ = ["Scene", "build_scene"]
