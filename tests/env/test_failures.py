"""Failure classes (``uav_mujoco.env.failures``): each class from a flight built to end in it."""

import numpy as np
from flights import STILL_MOVER, facing_a_mover, facing_a_wall

from uav_mujoco import SceneConfig, UavNavEnv
from uav_mujoco.env.actions import HOVER, direction_index
from uav_mujoco.env.failures import (
    FAILURE_CLASSES,
    FailureRecorder,
    count_failures,
    flight_of,
    static_class,
    timeout_class,
)


def _fly(env, action, steps=20):
    for _ in range(steps):
        _, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            return info
    raise AssertionError("the flight did not end")


def _wall_flight():
    """A UAV 1 m in front of a perm-2 wall, flying at it along the wall's thin axis."""
    env = FailureRecorder(UavNavEnv(permutation="perm2"))
    env.reset(seed=0)
    direction = facing_a_wall(env)
    return env, direction_index(direction)


def test_flying_into_a_wall_the_map_shows_is_a_mapped_static_hit():
    env, action = _wall_flight()
    info = _fly(env, action)
    assert info["collision"] == "static" and info["failure"] == "static_mapped"


def test_a_hit_whose_voxels_the_map_did_not_show_is_unmapped_and_a_shown_contact_voxel_is_grazing():
    env, action = _wall_flight()
    _fly(env, action)
    nav = env.unwrapped
    first = nav.sensor.window_origin_index(nav.position)
    empty = np.zeros((15, 15, 15), dtype=np.uint8)
    beyond = nav.position + 10.0  # an end point outside the window: never "mapped"
    assert static_class(flight_of(nav), nav.position, empty, first, beyond) == "static_unmapped"
    # the same contact with only the voxels around the contact point shown occupied: grazing
    contact = np.array(nav.data.contact[0].pos)
    shown = empty.copy()
    local = nav.scene.grid.index_of(contact) - first
    lo, hi = np.maximum(local - 1, 0), np.minimum(local + 2, 15)
    shown[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]] = 1
    assert static_class(flight_of(nav), nav.position, shown, first, beyond) == "static_grazing"


def test_flying_into_a_still_mover_is_the_uavs_approach():
    env = FailureRecorder(UavNavEnv(permutation="perm3", scene=SceneConfig(**STILL_MOVER)))
    env.reset(seed=0)
    command = facing_a_mover(env)
    info = _fly(env, direction_index(command))
    assert info["collision"] == "dynamic" and info["failure"] == "uav_approaching"


def test_timeouts_are_stuck_when_the_uav_stays_and_looping_when_it_moves_between_old_voxels():
    assert timeout_class([(1, 1, 1)] * 11) == "timeout_stuck"
    assert timeout_class([(1, 1, 1), (2, 1, 1)] * 6) == "timeout_looping"
    from gymnasium.wrappers import TimeLimit

    env = FailureRecorder(TimeLimit(UavNavEnv(permutation="perm1", max_episode_steps=6), 6))
    env.reset(seed=3)
    info = _fly(env, HOVER)
    assert not info["is_success"] and info["failure"] == "timeout_stuck"


def test_counts_list_every_class_and_skip_successes():
    infos = [{"failure": "static_mapped"}, {"failure": "static_mapped"}, {}, {"failure": "timeout_looping"}]
    counts = count_failures(infos)
    assert list(counts) == list(FAILURE_CLASSES)
    assert counts["static_mapped"] == 2 and counts["timeout_looping"] == 1 and sum(counts.values()) == 3


def test_evaluate_failures_classifies_every_failed_episode(tmp_path):
    import json
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    out = tmp_path / "f"
    args = ["--baselines", "greedy,random", "--permutations", "perm6", "--episodes", "8", "--failures"]
    done = subprocess.run(
        [sys.executable, str(root / "training" / "evaluate.py"), *args, "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    for row in json.loads(out.with_suffix(".json").read_text())["rows"]:
        failed = round(row["episodes"] * (1 - row["success_rate"]))
        assert sum(row[name] for name in FAILURE_CLASSES) == failed
        statics = sum(row[n] for n in FAILURE_CLASSES if n.startswith("static"))
        assert statics == round(row["episodes"] * row["static_collision_rate"])
    assert "static_mapped" in out.with_suffix(".csv").read_text().splitlines()[0]
