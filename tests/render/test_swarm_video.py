"""Videos of several UAVs: a trail and a goal per UAV in its colour, a caption counting outcomes."""

import subprocess
import sys
from pathlib import Path

import imageio.v2 as imageio
import numpy as np

from uav_mujoco.env.baselines import make_baseline
from uav_mujoco.multi import MultiUavEnv
from uav_mujoco.multi.evaluation import per_uav
from uav_mujoco.render.swarm_video import SwarmRenderer, outcome_counts, play_swarm
from uav_mujoco.scene.uav_body import UAV_COLOURS

ROOT = Path(__file__).resolve().parents[2]


def test_each_uav_leaves_a_trail_in_its_colour_and_the_caption_counts_outcomes():
    env = MultiUavEnv(permutation="perm1", n_uavs=2, algorithm="dqn")
    act = per_uav(make_baseline("greedy", env))
    with SwarmRenderer(env, 320, 240) as renderer:
        frames, outcomes = play_swarm(env, act, renderer, seed=3, fps=None, label="greedy")
        with_trails = renderer.frame().astype(int)  # the last state, without its caption band
        renderer.reset_trails()
        without = renderer.frame().astype(int)
    assert outcomes == ["success", "success"] and len(frames) == env.steps_taken + 1
    assert frames[0].shape[0] > 240  # the caption band on top
    trail = np.abs(with_trails - without).max(axis=2) > 30
    for colour in UAV_COLOURS[:2]:
        near = np.abs(with_trails - np.array(colour) * 255).max(axis=2) < 70
        assert (trail & near).sum() > 20, colour  # that UAV's trail is drawn, in its colour
    assert outcome_counts(outcomes) == "2 success"


def test_record_cli_with_uavs_writes_a_video_per_episode(tmp_path):
    args = "--policy greedy --permutation perm1 --uavs 3 --episodes 1 --fps 0 --width 160 --height 120".split()
    command = [sys.executable, str(ROOT / "training" / "record.py"), *args, "--out-dir", str(tmp_path)]
    result = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-2000:]
    assert "3 success" in result.stdout
    assert imageio.get_reader(tmp_path / "greedy_perm1_uavs3_ep0.mp4").count_frames() > 3
    bad = subprocess.run([*command, "--compare", "astar"], capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and "leave out --compare" in bad.stderr and "Traceback" not in bad.stderr
