"""Quadrotor-looking visual meshes built with trimesh: a body, four arms and four rotor discs."""

from __future__ import annotations

import functools
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import trimesh


def quadrotor_mesh(span: float = 0.34, body_height: float = 0.05) -> trimesh.Trimesh:
    """An X-frame quadrotor centred at the origin; ``span`` is the rotor-centre to rotor-centre diagonal."""
    import trimesh  # imported when a mesh is built (half a second): importing the package stays fast

    arm = span / 2.0
    parts = [trimesh.creation.box((0.32 * span, 0.22 * span, body_height))]
    rotor_radius = 0.22 * span
    for angle in np.deg2rad([45.0, 135.0, 225.0, 315.0]):
        direction = np.array([np.cos(angle), np.sin(angle), 0.0])
        beam = trimesh.creation.box((arm, 0.06 * span, 0.4 * body_height))
        beam.apply_transform(trimesh.transformations.rotation_matrix(angle, [0, 0, 1]))
        beam.apply_translation(direction * arm / 2.0)
        parts.append(beam)
        motor = trimesh.creation.cylinder(radius=0.06 * span, height=body_height, sections=16)
        motor.apply_translation(direction * arm + [0, 0, 0.25 * body_height])
        parts.append(motor)
        rotor = trimesh.creation.cylinder(radius=rotor_radius, height=0.1 * body_height, sections=24)
        rotor.apply_translation(direction * arm + [0, 0, 0.8 * body_height])
        parts.append(rotor)
    return trimesh.util.concatenate(parts)  # type: ignore[return-value]  # a Trimesh for Trimesh parts


@functools.lru_cache(maxsize=8)
def quadrotor_stl(span: float = 0.34) -> bytes:
    """Binary STL bytes of :func:`quadrotor_mesh` (cached: every scene shares them)."""
    data = quadrotor_mesh(span).export(file_type="stl")
    assert isinstance(data, bytes)  # binary STL
    return data
