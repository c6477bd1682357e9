"""Which UAV hit what in one physics substep of the multi-UAV env."""

from __future__ import annotations

import mujoco
import numpy as np

from uav_mujoco.scene.build import KIND_DYNAMIC

COLLISION_PRIORITY = {"none": 0, "static": 1, "dynamic": 2, "uav": 3}
"""When a UAV touches several things in one substep, the kind reported (a UAV–UAV hit ends the other too)."""


def record_collisions(
    data: mujoco.MjData, geom_kind: np.ndarray, uav_of_geom: np.ndarray, collision: dict[int, str], flying: list[int]
) -> list[int]:
    """Record the contacts of the ``flying`` UAVs into ``collision`` (UAV index -> kind, the highest of
    ``COLLISION_PRIORITY`` kept) and return those that collided in this substep. ``uav_of_geom``: per geom,
    the UAV whose collision sphere it is, or -1."""
    pairs = data.contact.geom[: data.ncon]
    owner = uav_of_geom[pairs]
    crashed: list[int] = []
    for (g1, g2), (a, b) in zip(pairs, owner):
        for me, other_geom, other_uav in ((a, g2, b), (b, g1, a)):
            if me < 0 or me not in flying:
                continue
            if other_uav >= 0:
                kind = "uav"
            else:
                kind = "dynamic" if geom_kind[other_geom] == KIND_DYNAMIC else "static"
            if COLLISION_PRIORITY[kind] > COLLISION_PRIORITY[collision[me]]:
                collision[me] = kind
            if me not in crashed:
                crashed.append(me)
    return crashed
