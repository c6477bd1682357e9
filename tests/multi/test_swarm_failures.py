"""Failure classes of swarm UAV-episodes (``uav_mujoco.multi.failures``)."""

import numpy as np
from flights import facing_a_wall

from uav_mujoco import UavNavEnv
from uav_mujoco.env.actions import HOVER, direction_index
from uav_mujoco.env.baselines import make_baseline
from uav_mujoco.env.failures import FailureRecorder
from uav_mujoco.multi import MultiUavEnv
from uav_mujoco.multi.evaluation import evaluate_swarm, per_uav
from uav_mujoco.multi.failures import SWARM_FAILURE_CLASSES, SwarmFailures, count_swarm_failures


def test_one_uav_gets_the_single_uav_class_of_every_failed_episode():
    single = FailureRecorder(UavNavEnv(permutation="perm6"))
    policy = make_baseline("greedy", single)
    expected = []
    for seed in range(6):
        obs, _ = single.reset(seed=seed)
        while True:
            obs, _, terminated, truncated, info = single.step(policy(obs))
            if terminated or truncated:
                expected.append(info.get("failure"))
                break
    swarm = MultiUavEnv(permutation="perm6", n_uavs=1)
    classes: list = []
    evaluate_swarm(per_uav(make_baseline("greedy", swarm)), swarm, 6, 0, classes)
    assert classes == expected and any(c is not None for c in classes)


def test_every_failed_uav_episode_has_one_class_and_uav_hits_are_their_own():
    env = MultiUavEnv(permutation="perm6", n_uavs=6)
    classes: list = []
    result = evaluate_swarm(per_uav(make_baseline("greedy", env)), env, 4, 0, classes)
    counts = count_swarm_failures(classes)
    assert list(counts) == list(SWARM_FAILURE_CLASSES) and len(classes) == result.uav_episodes
    assert sum(counts.values()) == round(result.uav_episodes * (1 - result.success_rate))
    statics = sum(v for k, v in counts.items() if k.startswith("static"))
    assert statics == round(result.uav_episodes * result.static_collision_rate)
    assert counts["uav_uav"] == round(result.uav_episodes * result.uav_collision_rate)


def test_a_uav_flown_into_a_wall_while_the_others_fly_on_is_a_mapped_hit_judged_at_its_crash():
    env = MultiUavEnv(permutation="perm2", n_uavs=2)
    env.reset(seed=0)

    class View:  # facing_a_wall places "the UAV" of an env: here UAV 0 of the swarm
        unwrapped = type("Nav", (), {"scene": env.scene, "place_uav": lambda self, p: env.place_uav(0, p)})()

    move = direction_index(facing_a_wall(View()))
    recorder = SwarmFailures(env)
    recorder.reset()
    for _ in range(20):
        actions = {name: (move if name == "uav_0" else HOVER) for name in env.agents}
        recorder.before(actions)
        _, _, terminated, _, infos = env.step(actions)
        recorder.after(infos)
        if terminated.get("uav_0"):
            break
    assert env.outcomes[0] == "static" and recorder.classes["uav_0"] == "static_mapped"
    crash = env.crashes["uav_0"]
    assert crash.contacts and np.linalg.norm(crash.position - env.position(0)) > 1.0  # parked since
