"""The physics part alone (``env/physics.py``, ``env/body.py``): no task, no reward, no observation."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np

from uav_mujoco.env.actions import StepReference
from uav_mujoco.env.physics import UavPhysics
from uav_mujoco.scene.build import build_scene
from uav_mujoco.scene.config import SceneConfig

PACKAGE = Path(__file__).resolve().parents[2] / "uav_mujoco"


def Hold(velocity) -> StepReference:
    """A velocity held for the step (m/s), as a velocity command's reference."""
    return StepReference(None, np.asarray(velocity, dtype=float), None)


def physics_of(n_uavs: int = 1, substeps: int = 20) -> UavPhysics:
    scene = build_scene(SceneConfig(kind="empty", n_movers=0, n_uavs=n_uavs), np.random.default_rng(0))
    return UavPhysics(scene, substeps, position_gain=5.0)


def test_mj_step_is_called_in_one_module_only():
    callers = set()
    for path in PACKAGE.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Attribute) and node.attr == "mj_step":
                callers.add(str(path.relative_to(PACKAGE)))
    assert callers == {"env/physics.py"}, callers


def test_a_placed_uav_reads_back_where_it_was_put_whatever_its_origin():
    physics = physics_of(n_uavs=3)
    for i, point in enumerate(([0.25, 0.25, 2.25], [1.75, -0.75, 1.25], [-2.25, 1.25, 3.75])):
        physics.place(i, point, velocity=(0.1 * i, 0.0, -0.2))
        assert np.allclose(physics.position(i), point, atol=1e-12)
        assert np.allclose(physics.data.xpos[physics.scene.uav_bodies[i]], point, atol=1e-12)  # poses follow
        assert np.allclose(physics.velocity(i), [0.1 * i, 0.0, -0.2])


def test_a_velocity_reference_is_flown_for_one_step_and_nothing_is_hit_in_free_space():
    physics = physics_of()
    start = np.array([0.25, 0.25, 2.25])
    physics.reset([start], [start + [3.0, 0.0, 0.0]], np.zeros((0, 3)))
    flown = physics.fly({0: Hold([0.5, 0.0, 0.0])})
    assert flown.collision == {0: "none"} and flown.crashes == {}
    step_time = physics.substeps * physics.dt
    moved = physics.position(0) - start
    # the servo's lag costs a little of the commanded 0.5 m/s x the step (25 ms time constant)
    assert 0.8 * 0.5 * step_time < moved[0] <= 0.5 * step_time and np.allclose(moved[1:], 0.0, atol=1e-9)
    assert np.allclose(physics.data.xpos[physics.scene.uav_body], physics.position(0))  # poses at qpos


def test_two_uavs_flying_into_each_other_both_report_a_uav_hit_and_stop_where_they_hit():
    physics = physics_of(n_uavs=3)
    centre = np.array([0.25, 0.25, 2.25])
    starts = [centre, centre + [1.0, 0.0, 0.0], centre + [0.0, 2.0, 0.0]]
    physics.reset(starts, starts, np.zeros((0, 3)))
    flown = physics.fly({0: Hold([1.0, 0, 0]), 1: Hold([-1.0, 0, 0]), 2: Hold([0.0, 0, 0])})
    assert flown.collision == {0: "uav", 1: "uav", 2: "none"} and set(flown.crashes) == {0, 1}
    gap = np.linalg.norm(flown.crashes[0].position - flown.crashes[1].position)
    assert gap <= 2 * physics.scene.config.uav.collision_radius + 1e-3  # they touch where they stopped
    assert np.allclose(physics.position(0), flown.crashes[0].position)  # pinned there
    other = physics.scene.uav_geoms[1]
    assert any(geom == other for geom, _ in flown.crashes[0].contacts)


def test_a_uav_flying_into_the_floor_reports_a_static_hit_and_the_step_ends_early():
    physics = physics_of()
    start = np.array([0.25, 0.25, 0.75])
    physics.reset([start], [start], np.zeros((0, 3)))
    seen = []
    flown = physics.fly({0: Hold([0.0, 0.0, -2.0])}, on_substep=lambda: seen.append(physics.position(0)[2]))
    assert flown.collision == {0: "static"}
    assert len(seen) < physics.substeps  # stopped at the hit, not flown through
    assert flown.crashes[0].position[2] < start[2]


def test_a_move_reference_is_flown_to_its_end_at_rest_by_the_servo_controller():
    from uav_mujoco.env.config import EnvConfig
    from uav_mujoco.env.moves import MoveTrajectory

    physics, move_time = physics_of(), EnvConfig().move_time  # the discrete mode's move, ending inside the step
    start, end = np.array([0.25, 0.25, 2.25]), np.array([0.75, 0.75, 2.75])
    physics.reset([start], [end], np.zeros((0, 3)))
    reference = StepReference(*MoveTrajectory(start, np.zeros(3), end, move_time).at(physics.substep_times))
    assert physics.fly({0: reference}).collision == {0: "none"}
    assert np.linalg.norm(physics.position(0) - end) < 0.005 and np.linalg.norm(physics.velocity(0)) < 0.05
