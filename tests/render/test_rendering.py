import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import imageio.v2 as imageio
import mujoco
import numpy as np
import pytest

import uav_mujoco
from uav_mujoco.env.policies import AStarFollower
from uav_mujoco.render.recording import Overlays, RolloutRenderer
from uav_mujoco.render.videos import contact_sheet, play_episode, write_video

ROOT = Path(__file__).resolve().parents[2]


def _project(model, data, camera: str, point, width: int, height: int):
    """Pixel (column, row) of a world point in a named camera (MuJoCo cameras look along -z)."""
    cam = model.camera(camera).id
    rot = data.cam_xmat[cam].reshape(3, 3)
    local = rot.T @ (np.asarray(point) - data.cam_xpos[cam])
    f = 0.5 * height / np.tan(np.deg2rad(model.cam_fovy[cam]) / 2)
    return int(round(width / 2 + f * local[0] / -local[2])), int(round(height / 2 - f * local[1] / -local[2]))


def _patch(frame, col, row, r=4):
    return frame[max(row - r, 0) : row + r + 1, max(col - r, 0) : col + r + 1].astype(int)


def test_frames_show_the_uav_and_the_goal_where_they_project():
    env = gym.make(uav_mujoco.ENV_IDS["perm2"])
    env.reset(seed=2)
    core = env.unwrapped
    with RolloutRenderer(env, 640, 480, "overview", Overlays(False, False, False)) as r:
        frame = r.frame()
        assert frame.mean() > 20 and frame.std() > 10  # not black, not flat
        model, data = core.scene.model, core.data
        for point, probe in ((core.episode.start, "uav"), (core.episode.goal, "goal")):
            col, row = _project(model, data, "overview", point, 640, 480)
            assert 0 <= col < 640 and 0 <= row < 480
            with_it = _patch(frame, col, row)
            # move the object away and render again: the pixels at its projection must change
            if probe == "uav":
                data.qpos[core.scene.uav_qpos] = [0, 0, -50]
            else:
                data.mocap_pos[core.scene.goal_mocap] = [0, 0, -50]
            mujoco.mj_forward(model, data)
            without = _patch(r.frame(), col, row)
            assert np.abs(with_it - without).sum() > 2000, probe
            colour = with_it.reshape(-1, 3).mean(axis=0)
            if probe == "uav":
                assert colour[2] > colour[0]  # the UAV is blue
            else:
                assert colour[0] > colour[2]  # the goal marker is red


def test_overlays_add_the_expected_geoms():
    env = gym.make(uav_mujoco.ENV_IDS["perm4"])
    env.reset(seed=4)
    core = env.unwrapped
    with RolloutRenderer(env, 320, 240, "chase", Overlays(goal=True, trail=False, voxels=True, astar=True)) as r:
        r.frame()
        centres, _ = r.voxel_cells()
        boxes = r.voxel_boxes()
        segments = len(core.episode.path) - 1
        assert r.added_geoms == len(boxes) - r.hidden_boxes + segments + 1
        assert 0 < len(boxes) <= len(centres)
        # the boxes cover exactly the occupied voxels: their voxel counts add up
        voxel = core.scene.grid.voxel
        assert sum(round(2 * half[2] / voxel + 0.2) for _, half, _ in boxes) == len(centres)
    with RolloutRenderer(env, 320, 240, "chase", Overlays(goal=False, trail=True, voxels=False)) as r:
        r.frame()
        assert r.added_geoms == 0  # one trail point: no segment yet
        env.step(uav_mujoco.env.actions.direction_index((0, 0, 1)))
        env.step(uav_mujoco.env.actions.direction_index((1, 0, 0)))
        r.frame()
        r.frame()
        assert r.added_geoms == 1


def test_video_reads_back_with_the_expected_frame_count(tmp_path):
    env = gym.make(uav_mujoco.ENV_IDS["perm1"])
    follower = AStarFollower(env)
    with RolloutRenderer(env, 320, 240, "chase") as r:
        frames, info = play_episode(env, follower, r, seed=1, on_start=follower.reset)
    assert info["is_success"]
    path = write_video(frames, tmp_path / "ep.mp4", fps=5)
    reader = imageio.get_reader(path)
    assert reader.count_frames() == len(frames)
    assert reader.get_data(0).shape == (240, 320, 3)
    gif = write_video(frames, tmp_path / "ep.gif", fps=5)
    assert len(imageio.mimread(gif)) == len(frames)
    sheet = contact_sheet(frames, tmp_path / "sheet.png")
    assert imageio.imread(sheet).shape[2] == 3


def test_record_cli_writes_videos_and_a_sheet(tmp_path):
    args = "--policy astar --permutation perm2 --episodes 1 --width 320 --height 240".split()
    command = [sys.executable, str(ROOT / "training" / "record.py"), *args, "--out-dir", str(tmp_path)]
    result = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-2000:]
    assert (tmp_path / "astar_perm2_ep0.mp4").stat().st_size > 1000
    assert (tmp_path / "astar_perm2_sheet.png").exists()


@pytest.mark.parametrize("backend", ["bogus", "osmesa-missing"])
def test_missing_gl_gives_a_clear_error_and_simulation_still_works(tmp_path, backend):
    env = dict(os.environ)
    if backend == "bogus":
        env["MUJOCO_GL"] = "bogus"
    else:  # simulate a GL library that cannot be loaded: point PyOpenGL at a platform that is absent
        env["MUJOCO_GL"] = "osmesa"
        env["PYOPENGL_OSMESA_LIBRARY_PATH"] = "/nonexistent/libOSMesa.so"
        env["LD_LIBRARY_PATH"] = str(tmp_path)
    code = (
        "import uav_mujoco, gymnasium as gym\n"
        "from uav_mujoco.gl import RenderingUnavailable\n"
        "env = gym.make('uav_mujoco/Perm1-v0', render_mode='rgb_array')\n"
        "env.reset(seed=0); env.step(0)\n"
        "try:\n"
        "    env.render()\n"
        "except RenderingUnavailable as e:\n"
        "    print('CLEAR', e)\n"
    )
    result = subprocess.run(
        [sys.executable, "-W", "ignore", "-c", code], env=env, capture_output=True, text=True, timeout=120
    )
    if backend != "bogus" and "CLEAR" not in result.stdout and result.returncode == 0:
        pytest.skip("an OSMesa library is installed on this machine: nothing to simulate")
    assert result.returncode == 0, result.stderr[-2000:]
    assert "CLEAR" in result.stdout
    assert "MUJOCO_GL=egl" in result.stdout and "MUJOCO_GL=osmesa" in result.stdout


def test_record_cli_without_gl_exits_with_the_clear_error(tmp_path):
    env = dict(os.environ, MUJOCO_GL="bogus")
    result = subprocess.run(
        [
            sys.executable,
            "-W",
            "ignore",
            str(ROOT / "training" / "record.py"),
            "--policy",
            "random",
            "--permutation",
            "perm1",
            "--episodes",
            "1",
            "--out-dir",
            str(tmp_path),
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 2
    assert "MUJOCO_GL=egl" in result.stderr and "Traceback" not in result.stderr


def test_curriculum_video_is_skipped_when_rendering_is_unavailable(monkeypatch, tmp_path):
    from uav_mujoco import gl
    from uav_mujoco.render import videos

    monkeypatch.setattr(gl, "_failure", ("bogus", RuntimeError("simulated")))
    from uav_mujoco.env.nav_env import make_env

    with pytest.warns(RuntimeWarning, match="no video recorded"):
        assert videos.record_policy_video(lambda obs: 13, make_env("perm1"), tmp_path / "v.mp4", seed=0) is None


def test_gymnasium_render_collection_gathers_the_frames_of_an_episode():
    env = gym.make(uav_mujoco.ENV_IDS["perm1"], render_mode="rgb_array", render_width=160, render_height=120)
    env = gym.wrappers.RenderCollection(env)
    env.reset(seed=0)
    steps = 0
    for _ in range(5):
        steps += 1
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            break
    frames = env.render()
    assert len(frames) == steps + 1 and frames[0].shape == (120, 160, 3) and frames[0].dtype == np.uint8
    assert any(not np.array_equal(frames[0], f) for f in frames[1:])


def test_gymnasium_record_video_wrapper_works(tmp_path):
    pytest.importorskip("moviepy", reason="the gym-video extra (pip install -e '.[gym-video]')")
    env = gym.make(uav_mujoco.ENV_IDS["perm1"], render_mode="rgb_array", render_width=320, render_height=240)
    env = gym.wrappers.RecordVideo(env, str(tmp_path / "videos"), episode_trigger=lambda i: True, disable_logger=True)
    env.reset(seed=0)
    for _ in range(15):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            break
    env.close()
    videos = list((tmp_path / "videos").glob("*.mp4"))
    assert videos and videos[0].stat().st_size > 1000


def test_wire_voxel_style_draws_the_same_boxes_as_outlines():
    env = gym.make(uav_mujoco.ENV_IDS["perm4"])
    env.reset(seed=4)
    with RolloutRenderer(env, 320, 240, "chase", Overlays(False, False, True, voxel_style="wire")) as r:
        r.frame()
        kinds = [
            int(r._renderer.scene.geoms[i].type)
            for i in range(r._renderer.scene.ngeom - r.added_geoms, r._renderer.scene.ngeom)
        ]
        assert r.added_geoms == len(r.voxel_boxes()) > 0
        assert int(mujoco.mjtGeom.mjGEOM_LINEBOX) in kinds
    with pytest.raises(ValueError, match="voxel_style='dots' is invalid"):
        Overlays(voxel_style="dots")


def test_rendering_leaves_the_observations_unchanged():
    from uav_mujoco.env.sensor import MapConfig

    cfg = MapConfig(channels=("occupancy", "movers", "previous"))
    plain = gym.make(uav_mujoco.ENV_IDS["perm3"], map=cfg)
    watched = gym.make(uav_mujoco.ENV_IDS["perm3"], map=cfg)
    plain.reset(seed=6)
    watched.reset(seed=6)
    with RolloutRenderer(watched, 160, 120, "chase") as r:
        for action in (22, 22, 14, 13, 4):
            r.frame()
            a, *_ = plain.step(action)
            b, *_ = watched.step(action)
            np.testing.assert_array_equal(a["map"], b["map"])


def test_smooth_playback_renders_the_physics_states_inside_each_step():
    from uav_mujoco.render.videos import frame_every, video_fps

    env = gym.make(uav_mujoco.ENV_IDS["perm1"])
    follower = AStarFollower(env)
    config = env.unwrapped.config
    assert frame_every(config, 25.0) == 2 and video_fps(config, 25.0) == pytest.approx(25.0)
    with RolloutRenderer(env, 160, 120, "chase", Overlays(False, False, False)) as r:
        frames, info = play_episode(env, follower, r, seed=1, on_start=follower.reset, fps=25.0)
        per_step, _ = play_episode(env, follower, r, seed=1, on_start=follower.reset)
    assert info["is_success"]
    simulated = info["steps"] * config.period
    assert len(frames) == 1 + round(simulated * 25.0)  # 25 frames per simulated second, plus the reset's
    assert len(per_step) == 1 + info["steps"]
    assert np.array_equal(frames[-1], per_step[-1])  # both end on the final state
    assert env.unwrapped.on_substep is None  # the hook is removed after the episode
    moved = [np.abs(a.astype(int) - b.astype(int)).sum() > 0 for a, b in zip(frames[:-1], frames[1:])]
    assert sum(moved) > 0.8 * len(moved)  # frames between steps show motion, not repeats
    with pytest.raises(ValueError, match="fps=0 is invalid"):
        frame_every(config, 0)


def test_captions_carry_the_episode_and_change_with_the_outcome():
    from uav_mujoco.render.video_layout import OUTCOME_COLOURS, band_height, caption

    frame = np.full((120, 160, 3), 90, dtype=np.uint8)
    band = band_height(160)
    a, b = caption(frame, "ppo | perm2 | step 3", "success"), caption(frame, "ppo | perm2 | step 3", "static")
    assert a.shape == (120 + band, 160, 3) and band % 8 == 0
    assert np.array_equal(a[band:], frame)  # the band sits above the picture, hiding none of it
    assert not np.array_equal(a[:band], b[:band])  # the outcome is written into the band
    plain = caption(frame, "ppo | perm2 | step 3")
    assert np.array_equal(plain[:band, :80], a[:band, :80])  # same text on the left
    green = np.all(np.abs(a[:band].astype(int) - OUTCOME_COLOURS["success"]) < 40, axis=2).sum()
    assert green > 10 and np.all(np.abs(b[:band].astype(int) - OUTCOME_COLOURS["success"]) < 40, axis=2).sum() == 0
    with pytest.raises(ValueError, match="outcome='crash' is invalid"):
        caption(frame, "x", "crash")
    env = gym.make(uav_mujoco.ENV_IDS["perm1"])
    follower = AStarFollower(env)
    with RolloutRenderer(env, 160, 120, "chase") as r:
        frames, info = play_episode(env, follower, r, seed=1, on_start=follower.reset, label="astar", hold=0.4)
    held = round(0.4 / env.unwrapped.config.period)
    assert len(frames) == 1 + info["steps"] + held and frames[0].shape == (120 + band, 160, 3)
    assert all(np.array_equal(f, frames[-1]) for f in frames[-held - 1 :])
    last_band = frames[-1][:band].astype(int)
    assert np.all(np.abs(last_band - OUTCOME_COLOURS["success"]) < 40, axis=2).sum() > 10
    assert np.all(np.abs(frames[0][:band].astype(int) - OUTCOME_COLOURS["success"]) < 40, axis=2).sum() == 0


def test_montage_tiles_episodes_into_a_grid():
    from uav_mujoco.render.video_layout import tile

    videos = [[np.full((20, 30, 3), 10 * (i + 1), np.uint8)] * n for i, n in enumerate((3, 5, 2))]
    grid = tile(videos)
    assert len(grid) == 5 and grid[0].shape == (40, 60, 3)  # 3 episodes: 2 x 2 tiles
    assert (grid[4][:20, :30] == 10).all() and (grid[4][:20, 30:] == 20).all() and (grid[4][20:, :30] == 30).all()
    assert (grid[0][20:, 30:] == 0).all()  # the empty cell
    side = tile(videos[:2], columns=2)
    assert side[0].shape == (20, 60, 3)
    with pytest.raises(ValueError, match="shape"):
        tile([videos[0], [np.zeros((10, 10, 3), np.uint8)]])


def test_record_cli_grid_and_compare(tmp_path):
    base = [
        sys.executable,
        str(ROOT / "training" / "record.py"),
        "--permutation",
        "perm1",
        "--episodes",
        "2",
        "--width",
        "160",
        "--height",
        "120",
        "--out-dir",
        str(tmp_path),
    ]
    for extra in (["--policy", "greedy", "--grid"], ["--policy", "greedy", "--compare", "astar", "--fps", "0"]):
        result = subprocess.run(base + extra, capture_output=True, text=True, timeout=300)
        assert result.returncode == 0, result.stderr[-2000:]
    grid = imageio.get_reader(tmp_path / "greedy_perm1_grid.mp4").get_data(0)
    assert grid.shape[1] == 2 * 160
    side = imageio.get_reader(tmp_path / "greedy_vs_astar_perm1_ep1.mp4")
    assert side.get_data(0).shape[1] == 2 * 160
    bad = subprocess.run(base + ["--compare", "nope"], capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "--compare='nope' is invalid" in bad.stderr
