"""Why each UAV of a swarm episode failed, by the single-UAV classes (``uav_mujoco.env.failures``).

``SwarmFailures`` follows a ``MultiUavEnv`` step by step (``before`` each step with the actions, ``after``
it with its outputs) and names the class of every UAV whose episode failed: static hits (mapped, grazing,
unmapped: judged on the map that UAV saw before the step, where the other UAVs are occupied like the
movers), mover hits (by which of the two approached), timeouts (stuck or looping), and ``uav_uav`` for
a UAV–UAV collision, a class of its own.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from uav_mujoco.env.failures import (
    FAILURE_CLASSES,
    Flight,
    count_classes,
    intended_end,
    map_before,
    mover_class,
    movers_now,
    static_class,
    timeout_class,
)

SWARM_FAILURE_CLASSES = (*FAILURE_CLASSES, "uav_uav")


class SwarmFailures:
    """The failure class of every UAV-episode of ``env`` (a MultiUavEnv); ``reset`` after each env reset."""

    def __init__(self, env: Any):
        self.env = env

    def flight(self, index: int) -> Flight:
        env, scene = self.env, self.env.scene
        uav_geom = int(scene.uav_geoms[index])
        return Flight(env.config, env.sensors[index], scene.grid, env.data, scene.model, uav_geom, scene.mover_mocap)

    def reset(self) -> None:
        env = self.env
        self._voxels: list[list[tuple[int, ...]]] = [[self._voxel(i)] for i in range(env.n_uavs)]
        self.classes: dict[str, str] = {}
        """Agent -> its failure class, for the UAVs whose episode has failed."""

    def _voxel(self, index: int) -> tuple[int, ...]:
        return tuple(int(v) for v in self.env.sensors[index].centre_index(self.env.position(index)))

    def before(self, actions: dict[str, Any]) -> None:
        """Note each flying UAV's start, map, intended end and the movers, before ``env.step(actions)``."""
        env = self.env
        self._pending: dict[str, tuple] = {}
        movers = movers_now(self.flight(0))  # the same movers for every UAV
        for name in env.agents:
            i = env.possible_agents.index(name)
            flight = self.flight(i)
            start = env.position(i)
            first, occupancy = map_before(flight)
            self._pending[name] = (flight, start, first, occupancy, intended_end(flight, actions[name], start), movers)

    def after(self, infos: dict[str, dict]) -> None:
        """Classify the UAVs whose episode failed in the step whose ``infos`` these are."""
        env = self.env
        for name, (flight, start, first, occupancy, end, movers) in self._pending.items():
            i = env.possible_agents.index(name)
            collision = infos[name]["collision"]
            if collision == "none":
                self._voxels[i].append(self._voxel(i))
                if env.outcomes[i] == "timeout":
                    self.classes[name] = timeout_class(self._voxels[i])
                continue
            crash = env.crashes[name]
            flight, position = replace(flight, contacts=crash.contacts), crash.position
            if collision == "static":
                self.classes[name] = static_class(flight, position, occupancy, first, end)
            elif collision == "dynamic":
                self.classes[name] = mover_class(flight, position, start, movers)
            else:
                self.classes[name] = "uav_uav"


def count_swarm_failures(classes: list[str | None]) -> dict[str, int]:
    """UAV-episodes per class (every class listed, 0 where none); None marks a UAV that did not fail."""
    return count_classes(classes, SWARM_FAILURE_CLASSES)
