import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

from uav_mujoco import UavNavEnv  # noqa: E402
from uav_mujoco.agents.extractor import VoxelExtractor  # noqa: E402
from uav_mujoco.agents.factory import ALGORITHM_CLASSES, extractors  # noqa: E402
from uav_mujoco.agents.overrides import parse_assignment  # noqa: E402
from uav_mujoco.agents.preset import PRESET_FILES, AgentPreset  # noqa: E402
from uav_mujoco.env.sensor import MapConfig  # noqa: E402
from uav_mujoco.errors import ConfigError  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
SCRIPT = ROOT / "training" / "run_curriculum.py"
# tiny budgets: a few hundred steps per stage
TINY = {
    "ppo": [
        "--set",
        "ppo.n_envs=2",
        "--set",
        "ppo.hyperparameters.n_steps=64",
        "--set",
        "ppo.hyperparameters.batch_size=64",
        "--set",
        "ppo.hyperparameters.n_epochs=2",
    ],
    "dqn": [
        "--set",
        "dqn.hyperparameters.learning_starts=50",
        "--set",
        "dqn.hyperparameters.batch_size=32",
        "--set",
        "dqn.hyperparameters.buffer_size=2000",
    ],
    "ddpg": [
        "--set",
        "ddpg.hyperparameters.learning_starts=50",
        "--set",
        "ddpg.hyperparameters.batch_size=32",
        "--set",
        "ddpg.hyperparameters.buffer_size=2000",
        "--set",
        "ddpg.hyperparameters.train_freq=50",
    ],
}


@pytest.mark.parametrize("channels", [("occupancy",), ("occupancy", "movers", "previous")])
def test_extractor_shape_and_gradients_reach_every_layer(channels):
    env = UavNavEnv(permutation="perm3", map=MapConfig(channels=channels))
    space = env.observation_space
    extractor = VoxelExtractor(space)
    batch = {
        "map": torch.as_tensor(np.stack([space["map"].sample() for _ in range(5)])),
        "goal": torch.as_tensor(np.stack([space["goal"].sample() for _ in range(5)])),
    }
    features = extractor(batch)
    assert features.shape == (5, extractor.features_dim)
    features.square().sum().backward()
    for name, p in extractor.named_parameters():
        assert p.grad is not None and p.grad.abs().sum() > 0, name


def test_extractor_takes_velocity_and_offset_when_observed():
    env = UavNavEnv(permutation="perm2", algorithm="ddpg", observe_velocity=True, observe_offset=True)
    space = env.observation_space
    extractor = VoxelExtractor(space)
    assert extractor.with_velocity and extractor.with_offset
    batch = {key: torch.as_tensor(np.stack([space[key].sample() for _ in range(4)])) for key in space.spaces}
    features = extractor(batch)
    features.square().sum().backward()
    first = extractor.goal_net[0].weight
    assert first.shape[1] == 13 and first.grad[:, 7:].abs().sum() > 0  # the 6 extra inputs get gradients


def test_unpadded_second_layer_is_cheaper_and_still_sees_every_corner_of_the_map(tmp_path):
    from uav_mujoco.agents.factory import build_model, make_vec_env

    torch.manual_seed(0)
    env = UavNavEnv(permutation="perm2")
    space = env.observation_space
    padded, unpadded = VoxelExtractor(space), VoxelExtractor(space, neighbours=False, conv2_padding=0)
    assert padded.map_net[5].in_features == 32 * 27 and unpadded.map_net[5].in_features == 32 * 8
    assert unpadded.features_dim == padded.features_dim - 27  # the same map and goal features, no raw bits
    empty = {"map": torch.zeros((1, *space["map"].shape), dtype=torch.uint8), "goal": torch.ones((1, 3))}
    base = unpadded(empty)
    for corner in [(0, 0, 0), (14, 0, 14), (14, 14, 14), (7, 7, 7)]:
        marked = {"map": empty["map"].clone(), "goal": empty["goal"]}
        marked["map"][0, 0][corner] = 1
        assert not torch.equal(unpadded(marked), base), corner  # seen through a 5 -> 2 window

    preset = AgentPreset.load("dqn", "tuned").with_changes({"policy": {"conv2_padding": 0}})
    venv = make_vec_env("perm1", preset, seed=0)
    model = build_model(preset, venv, 0)
    assert model.q_net.features_extractor.map_net[2].padding == (0, 0, 0)
    model.save(tmp_path / "unpadded")
    loaded = ALGORITHM_CLASSES["dqn"].load(tmp_path / "unpadded", device="cpu")
    assert loaded.q_net_target.features_extractor.map_net[5].in_features == 32 * 8
    default = build_model(AgentPreset.load("dqn", "tuned"), venv, 0)
    assert "features_extractor_kwargs" not in default.policy_kwargs  # the committed policies' settings
    with pytest.raises(ConfigError, match="policy.conv2_padding=2 is invalid: must be 0 or 1"):
        AgentPreset.load("dqn").with_changes({"policy": {"conv2_padding": 2}})
    venv.close()


def _run(tmp_path: Path, algorithm: str, *extra: str, video: bool = False) -> subprocess.CompletedProcess:
    cmd = [
        sys.executable,
        str(SCRIPT),
        "--algo",
        algorithm,
        "--stages",
        "perm1,perm2",
        "--steps-per-stage",
        "300",
        "--eval-freq",
        "150",
        "--eval-episodes",
        "2",
        "--no-progress",
        "--no-compare",
        "--run-dir",
        str(tmp_path / "run"),
        *TINY[algorithm],
        *extra,
    ] + ([] if video else ["--no-video"])
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=tmp_path)


def _extractor_tensors(path: Path, algorithm: str) -> dict[str, dict[str, "torch.Tensor"]]:
    model = ALGORITHM_CLASSES[algorithm].load(path, device="cpu")
    return {name: {k: v.clone() for k, v in m.state_dict().items()} for name, m in extractors(model).items()}


def _head_tensors(path: Path, algorithm: str) -> dict[str, "torch.Tensor"]:
    model = ALGORITHM_CLASSES[algorithm].load(path, device="cpu")
    return {k: v.clone() for k, v in model.policy.state_dict().items() if "features_extractor" not in k}


@pytest.mark.parametrize("algorithm", ["ppo", "dqn", "ddpg"])
def test_two_stages_transfer_weights_and_freeze_the_extractor(tmp_path, algorithm):
    result = _run(tmp_path, algorithm, "--freeze-extractor", video=algorithm == "ppo")
    assert result.returncode == 0, result.stderr[-3000:]
    folder = tmp_path / "run" / algorithm
    if algorithm == "ppo":  # each stage ends with a short video of the policy
        for stage in ("stage1_perm1", "stage2_perm2"):
            assert (folder / stage / "rollout.mp4").stat().st_size > 1000
    first, second = folder / "stage1_perm1" / "final_model.zip", folder / "stage2_perm2" / "final_model.zip"
    a, b = _extractor_tensors(first, algorithm), _extractor_tensors(second, algorithm)
    online = next(iter(a))
    for copy in a:
        for key, value in a[copy].items():
            if copy.endswith("_target"):
                # target copies only move toward the frozen online weights (hard or soft updates)
                lo = torch.minimum(value, a[copy.removesuffix("_target")][key]) - 1e-6
                hi = torch.maximum(value, a[copy.removesuffix("_target")][key]) + 1e-6
                assert bool(((b[copy][key] >= lo) & (b[copy][key] <= hi)).all()), (copy, key)
            else:  # stage 2 started from stage 1's extractor and left it untouched
                assert torch.equal(b[copy][key], value), (copy, key)
    assert online in ("policy", "q_net", "actor")
    heads_a, heads_b = _head_tensors(first, algorithm), _head_tensors(second, algorithm)
    assert any(not torch.equal(heads_a[k], heads_b[k]) for k in heads_a), "stage 2 trained nothing"
    state = json.loads((folder / "state.json").read_text())
    assert state["done"] == [0, 1]
    rows = (folder / "eval.csv").read_text().splitlines()
    assert rows[0].startswith("algorithm,stage,permutation,timesteps")
    assert {line.split(",")[2] for line in rows[1:]} == {"perm1", "perm2"}
    for metric in ("success_rate", "collision_rate", "mean_path_length", "spl"):
        assert (folder / "plots" / f"{algorithm}_{metric}.png").stat().st_size > 1000
    # one printed line per evaluation row, a summary per stage, the end table; run-level plots and levels
    printed = [line for line in result.stdout.splitlines() if line.startswith(f"{algorithm} perm")]
    evaluations = [line for line in printed if " step " in line]
    assert len(evaluations) == len(rows) - 1, result.stdout
    assert sum(" done (" in line for line in printed) == 2
    assert result.stdout.rstrip().splitlines()[-1].split()[:3] == [algorithm, "2", "perm2"]
    levels = json.loads((tmp_path / "run" / "baselines.json").read_text())
    assert levels["perm1"]["astar"]["success_rate"] == 1.0 and set(levels) == {"perm1", "perm2"}
    assert (tmp_path / "run" / "plots" / "run_success_rate.png").stat().st_size > 1000
    config = json.loads((tmp_path / "run" / "config.json").read_text())
    assert config["presets"][algorithm]["hyperparameters"]["batch_size"] in (32, 64)
    assert "run_curriculum.py" in (tmp_path / "run" / "command.txt").read_text()


def test_without_freezing_stage_two_keeps_training_the_extractor(tmp_path):
    result = _run(tmp_path, "dqn")
    assert result.returncode == 0, result.stderr[-3000:]
    folder = tmp_path / "run" / "dqn"
    a = _extractor_tensors(folder / "stage1_perm1" / "final_model.zip", "dqn")["q_net"]
    b = _extractor_tensors(folder / "stage2_perm2" / "final_model.zip", "dqn")["q_net"]
    assert any(not torch.equal(a[k], b[k]) for k in a)


@pytest.mark.slow
def test_resume_after_kill_does_not_redo_finished_stages(tmp_path):
    run_dir = tmp_path / "run"
    cmd = [
        sys.executable,
        str(SCRIPT),
        "--algo",
        "ppo",
        "--stages",
        "perm1,perm2",
        "--steps-per-stage",
        "2000",
        "--eval-freq",
        "500",
        "--eval-episodes",
        "2",
        "--no-progress",
        "--no-compare",
        "--no-video",
        "--run-dir",
        str(run_dir),
        *TINY["ppo"],
    ]
    proc = subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    state_file = run_dir / "ppo" / "state.json"
    deadline = time.time() + 1800  # an event bound, generous for a loaded machine
    killed = False
    while time.time() < deadline and proc.poll() is None:
        if state_file.exists():
            state = json.loads(state_file.read_text())
            if state["done"] == [0] and state["current"] == 1 and state["points"]:  # a stage-2 checkpoint
                os.kill(proc.pid, signal.SIGKILL)
                killed = True
                break
        time.sleep(0.2)
    proc.wait(timeout=600)
    assert killed, "the run ended before it could be interrupted"
    stage1 = run_dir / "ppo" / "stage1_perm1" / "final_model.zip"
    stamp = stage1.stat().st_mtime_ns
    rows_before = [r for r in (run_dir / "ppo" / "eval.csv").read_text().splitlines()[1:] if r.split(",")[1] == "1"]
    resumed = subprocess.run(
        [sys.executable, str(SCRIPT), "--resume", str(run_dir), "--no-progress", "--no-video"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert stage1.stat().st_mtime_ns == stamp  # stage 1 was not trained again
    rows_after = [r for r in (run_dir / "ppo" / "eval.csv").read_text().splitlines()[1:] if r.split(",")[1] == "1"]
    assert rows_after == rows_before
    assert json.loads(state_file.read_text())["done"] == [0, 1]
    model = ALGORITHM_CLASSES["ppo"].load(run_dir / "ppo" / "stage2_perm2" / "final_model.zip", device="cpu")
    assert model.num_timesteps >= 4000  # both stages' budgets, counted across the interruption


@pytest.mark.parametrize(
    "argv,message",
    [
        (["--algo", "sac"], "--algo 'sac' is invalid: choose from ppo, dqn, ddpg or 'all'"),
        (["--stages", "perm1,perm7"], "stage='perm7' is invalid: must be one of perm1"),
        (["--set", "hyperparameters.lerning_rate=1"], "key 'lerning_rate' is invalid: valid keys are"),
        (["--set", "dqn.action_mode=continuous", "--algo", "dqn"], "action_mode='continuous' does not fit dqn"),
        (["--set", "ddpg.action_mode=discrete", "--algo", "ddpg"], "action_mode='discrete' does not fit ddpg"),
        (["--set", "reward=sac"], "reward='sac' is invalid: must be one of dqn, ddpg, ppo"),
        (["--set", "n_envs=0"], "n_envs=0 is invalid"),
        (["--set", "learning_rate"], "use KEY=VALUE"),
        (["--steps-per-stage", "0"], "--steps-per-stage='0' is invalid: give an integer >= 1"),
        (["--start-stage", "9"], "start_stage=9 is invalid: must be in 1..2"),
        (["--advance-threshold", "1.5"], "advance_threshold=1.5 is invalid"),
        (["--torch-threads", "0"], "--torch-threads=0 is invalid: must be 'auto' or an integer >= 1"),
        (["--torch-threads", "two"], "--torch-threads=two is invalid: must be 'auto' or an integer >= 1"),
    ],
)
def test_cli_errors_name_the_valid_values(argv, message, capsys):
    sys.path.insert(0, str(SCRIPT.parent))
    try:
        import run_curriculum
    finally:
        sys.path.pop(0)
    with pytest.raises(SystemExit) as exit_info:
        run_curriculum.main(argv + ["--no-progress"])
    assert exit_info.value.code == 2
    assert message in capsys.readouterr().err


def test_presets_hold_table_two():
    ppo, dqn, ddpg = (AgentPreset.load(a) for a in ("ppo", "dqn", "ddpg"))
    assert {
        k: getattr(ppo.hyperparameters, k)
        for k in ("learning_rate", "batch_size", "n_steps", "gamma", "ent_coef", "n_epochs")
    } == dict(learning_rate=3e-5, batch_size=1024, n_steps=2048, gamma=0.995, ent_coef=0.01, n_epochs=10)
    assert ppo.n_envs * ppo.hyperparameters.n_steps == 8192 and ppo.vec_normalize
    h = dqn.hyperparameters
    assert (
        h.learning_rate,
        h.batch_size,
        h.buffer_size,
        h.gamma,
        h.target_update_interval,
        h.train_freq,
        h.gradient_steps,
        h.exploration_initial_eps,
        h.exploration_final_eps,
        h.tau,
    ) == (1e-4, 256, 100_000, 0.995, 250, 4, 1, 1.0, 0.15, 0.005)
    h = ddpg.hyperparameters
    assert (
        h.learning_rate,
        h.critic_learning_rate,
        h.batch_size,
        h.buffer_size,
        h.tau,
        h.train_freq,
        h.gradient_steps,
        h.weight_decay,
    ) == (1e-4, 2e-5, 256, 25_000, 0.001, 200, 3, 1e-4)
    assert ddpg.ou_sigma == 0.2 and ddpg.action_mode == "continuous" and dqn.action_mode == "discrete"
    assert (ppo.reward, dqn.reward, ddpg.reward) == ("ppo", "dqn", "ddpg")


def test_preset_overrides():
    changed = AgentPreset.load("ppo").with_changes(parse_assignment("hyperparameters.gamma=0.9"))
    assert changed.hyperparameters.gamma == 0.9
    with pytest.raises(ConfigError, match="hyperparameters.gamma=.x. is invalid: must be a finite number"):
        AgentPreset.load("ppo").with_changes({"hyperparameters": {"gamma": "x"}})


@pytest.mark.parametrize("value", [-1, 1.5])
def test_a_bad_continued_schedule_is_refused_naming_the_field(value):
    with pytest.raises(ConfigError, match=rf"hyperparameters.gradient_steps_continued={value} is invalid: must be an"):
        AgentPreset.load("ddpg", "tuned").with_changes({"hyperparameters": {"gradient_steps_continued": value}})
    with pytest.raises(ConfigError, match="key 'gradient_steps_continued' is invalid"):
        AgentPreset.load("ppo").with_changes({"hyperparameters": {"gradient_steps_continued": 2}})


def test_set_assignments_split_into_shared_and_per_algorithm_changes():
    from uav_mujoco.agents.overrides import split_assignments

    shared, by_algorithm = split_assignments(
        ["map_channels=['occupancy','visited']", "ddpg.env.waypoint_snap=true", "ddpg.env.waypoint_origin='voxel'"]
    )
    assert shared == {"map_channels": ["occupancy", "visited"]}
    assert by_algorithm["ddpg"] == {"env": {"waypoint_snap": True, "waypoint_origin": "voxel"}}
    assert by_algorithm["ppo"] == by_algorithm["dqn"] == {}


def test_train_benchmark_refuses_a_bad_set_before_measuring():
    bench = ROOT / "benchmarks" / "bench_train.py"
    out = subprocess.run(
        [sys.executable, str(bench), "--algorithms", "ddpg", "--set", "ddpg.action_mode=bogus"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 2
    assert "action_mode='bogus' does not fit ddpg: it takes 'continuous' or 'waypoint'" in out.stderr


@pytest.mark.parametrize(
    "argv,message",
    [
        (["--algorithm", "ppo"], "--algorithm 'ppo' is invalid: choose from dqn, ddpg"),
        (["--change", "policy.conv2_padding=3"], "policy.conv2_padding=3 is invalid: must be 0 or 1"),
        (["--rounds", "0"], "--rounds=0 is invalid: must be an integer >= 1"),
        (["--change", "dqn.policy.conv2_padding=3"], "policy.conv2_padding=3 is invalid: must be 0 or 1"),
        (["--set", "ddpg.policy.conv2_padding=0"], "--set ddpg.policy... is invalid here: this run measures dqn"),
        (["--learn", "-1"], "--learn=-1 is invalid: must be >= 1 (env steps a round), or 0"),
    ],
)
def test_update_benchmark_refuses_bad_input_before_building_models(argv, message):
    bench = ROOT / "benchmarks" / "bench_update.py"
    out = subprocess.run([sys.executable, str(bench), *argv], capture_output=True, text=True, timeout=120)
    assert out.returncode == 2
    assert message in out.stderr


def test_reward_scales_replace_table_one_scales_in_the_env_and_the_saved_settings():
    from uav_mujoco.agents.loading import saved_preset
    from uav_mujoco.env.rewards import TABLE_I_REWARDS

    preset = AgentPreset.load("ddpg", "tuned").with_changes(parse_assignment("reward_scales.step=-0.5"))
    reward = preset.make_env("perm2").unwrapped.config.reward
    assert reward.step == -0.5 and reward.dist == TABLE_I_REWARDS["ddpg"].dist == 4.0
    assert AgentPreset.load("ddpg").env_config("perm2").reward == TABLE_I_REWARDS["ddpg"]
    # a saved model flies the reward it trained with
    assert saved_preset("ddpg", {"preset": preset.to_dict()}, "x").env_config("perm2").reward == reward
    with pytest.raises(ConfigError, match="reward_scales.stpe is invalid: valid reward scales are goal, collision"):
        AgentPreset.load("ddpg").with_changes({"reward_scales": {"stpe": -0.5}})
    with pytest.raises(ConfigError, match="RewardConfig.step=nan is invalid: must be a finite number"):
        AgentPreset.load("ddpg").with_changes({"reward_scales": {"step": float("nan")}})
    with pytest.raises(ConfigError, match="key 'reward_scales' must be a table of RewardConfig fields"):
        AgentPreset.load("ddpg").with_changes({"reward_scales": 3})


def test_tuned_presets_change_only_what_they_list():
    paper, tuned = AgentPreset.load("dqn", "paper"), AgentPreset.load("dqn", "tuned")
    assert paper.hyperparameters.tau == 0.005 and tuned.hyperparameters.tau == 1.0
    assert replace(tuned.hyperparameters, tau=paper.hyperparameters.tau) == paper.hyperparameters
    assert (paper.preset_file, tuned.preset_file) == ("paper", "tuned")
    assert AgentPreset.load("ddpg", "tuned").hyperparameters.train_freq == 20
    from uav_mujoco.agents.factory import stage_gradient_steps

    # DDPG tuned: six updates per 20 env steps from new weights, two from trained ones; paper: 3 always
    schedules = {v: [stage_gradient_steps(AgentPreset.load("ddpg", v), c) for c in (False, True)] for v in PRESET_FILES}
    assert schedules == {"paper": [3, 3], "tuned": [6, 2]}
    assert stage_gradient_steps(AgentPreset.load("dqn", "tuned"), True) == 1
    assert stage_gradient_steps(AgentPreset.load("ppo", "tuned"), True) is None
    with pytest.raises(ConfigError, match="preset='fast' is invalid: must be one of paper, tuned"):
        AgentPreset.load("ppo", "fast")


def test_ddpg_shared_extractor_is_trained_by_the_critic_alone(tmp_path):
    from uav_mujoco.agents.factory import DDPGTwoRates, build_model, make_vec_env

    tiny = {"learning_starts": 50, "batch_size": 32, "buffer_size": 2000, "train_freq": 25, "gradient_steps": 2}
    changes = {"policy": {"share_extractor": True}, "hyperparameters": tiny}
    preset = AgentPreset.load("ddpg", "tuned").with_changes(changes)
    venv = make_vec_env("perm1", preset, 0)
    model = build_model(preset, venv, 0)
    policy = model.policy
    assert policy.actor.features_extractor is policy.critic.features_extractor
    assert policy.actor_target.features_extractor is policy.critic_target.features_extractor
    shared = {id(p) for p in policy.actor.features_extractor.parameters()}
    in_group = lambda opt: {id(p) for group in opt.param_groups for p in group["params"]}  # noqa: E731
    assert not shared & in_group(policy.actor.optimizer) and shared <= in_group(policy.critic.optimizer)

    def snapshot(module):
        return {k: v.clone() for k, v in module.state_dict().items()}

    # with the critic's learning rate at 0 only the actor learns: the extractor must not move
    model.critic_learning_rate = 0.0
    extractor, mu = snapshot(policy.actor.features_extractor), snapshot(policy.actor.mu)
    model.learn(total_timesteps=150)
    assert all(torch.equal(v, policy.actor.features_extractor.state_dict()[k]) for k, v in extractor.items())
    assert any(not torch.equal(v, policy.actor.mu.state_dict()[k]) for k, v in mu.items())
    model.critic_learning_rate = 1e-3
    model.learn(total_timesteps=100, reset_num_timesteps=False)
    assert any(not torch.equal(v, policy.actor.features_extractor.state_dict()[k]) for k, v in extractor.items())
    # exactly one soft update of the shared extractor's target per gradient step (SB3's sharing does two)
    target = snapshot(policy.actor_target.features_extractor)
    model.train(gradient_steps=1, batch_size=32)
    online = dict(policy.actor.features_extractor.named_parameters())
    for k, v in policy.actor_target.features_extractor.named_parameters():
        expected = (1 - model.tau) * target[k] + model.tau * online[k]
        assert torch.allclose(v, expected, atol=1e-7), k
    model.save(tmp_path / "shared")
    loaded = DDPGTwoRates.load(tmp_path / "shared", env=venv)
    assert loaded.actor.features_extractor is loaded.critic.features_extractor
    assert len(in_group(loaded.critic.optimizer)) == len(in_group(policy.critic.optimizer))
    loaded.learn(total_timesteps=60, reset_num_timesteps=False)
    venv.close()


def test_thread_governor_drops_to_one_thread_under_load_and_comes_back():
    from uav_mujoco.training.threads import ThreadGovernor

    now, machine, cpu, applied = [0.0], [0.0], [0.0], []
    governor = ThreadGovernor(
        2, interval=30, clock=lambda: now[0], machine=lambda: machine[0], cpu=lambda: cpu[0],
        apply=applied.append, sleep=lambda s: None,
    )  # fmt: skip
    assert governor.threads == 2 and applied == [2]

    def after(seconds, others, own):
        now[0] += seconds
        cpu[0] += own * seconds
        machine[0] += (others + own) * seconds
        return governor.poll()

    assert after(10, 1.0, 1.0) is None  # not yet time to look
    assert after(25, 0.0, 1.9) is None  # the machine is busy with this process's own threads only
    assert after(30, 1.0, 1.0) == 1 and applied[-1] == 1  # another process keeps a core busy
    assert after(30, 0.5, 1.0) is None  # inside the hysteresis gap: stays at 1
    assert after(30, 0.1, 1.0) == 2 and governor.others == pytest.approx(0.1)
    busy = ThreadGovernor(2, machine=lambda: None, load=lambda: 1.2, cpu=lambda: 0.0, apply=applied.append)
    assert busy.threads == 1  # without /proc/stat the load average stands in


def test_ddpg_td3_options_delay_the_actor_and_are_checked():
    from uav_mujoco.agents.factory import build_model, make_vec_env

    tiny = {"learning_starts": 500, "batch_size": 16, "buffer_size": 500}
    td3 = {"policy_delay": 2, "target_policy_noise": 0.2, "target_noise_clip": 0.5}
    preset = AgentPreset.load("ddpg", "tuned").with_changes({"hyperparameters": {**tiny, **td3}})
    venv = make_vec_env("perm1", preset, 0)
    model = build_model(preset, venv, 0)
    assert (model.policy_delay, model.target_policy_noise, model.target_noise_clip) == (2, 0.2, 0.5)
    model.learn(total_timesteps=60)  # fills the buffer; no update before learning_starts
    actor = {k: v.clone() for k, v in model.actor.state_dict().items()}
    critic = {k: v.clone() for k, v in model.critic.state_dict().items()}
    changed = lambda net, before: any(not torch.equal(v, net.state_dict()[k]) for k, v in before.items())  # noqa: E731
    model.train(gradient_steps=1, batch_size=16)
    assert changed(model.critic, critic) and not changed(model.actor, actor)
    model.train(gradient_steps=1, batch_size=16)
    assert changed(model.actor, actor)
    venv.close()
    paper = AgentPreset.load("ddpg", "paper")
    venv = make_vec_env("perm1", paper, 0)
    plain = build_model(paper, venv, 0)
    assert (plain.policy_delay, plain.target_noise_clip) == (1, 0.0)  # DDPG itself
    venv.close()
    for bad, message in (
        ({"policy_delay": 0}, "policy_delay=0 is invalid: must be an integer >= 1"),
        ({"target_policy_noise": -0.1}, "target_policy_noise=-0.1 is invalid"),
    ):
        with pytest.raises(ConfigError, match=message):
            AgentPreset.load("ddpg", "tuned").with_changes({"hyperparameters": bad})


@pytest.mark.parametrize("algorithm", ["ppo", "dqn", "ddpg"])
def test_every_optimizer_is_fused_adam_with_the_presets_own_settings(algorithm):
    from uav_mujoco.agents.factory import build_model, make_vec_env

    preset = AgentPreset.load(algorithm, "tuned")
    venv = make_vec_env("perm1", preset, 0)
    model = build_model(preset, venv, 0)
    policy = model.policy
    optimizers = [policy.optimizer] if algorithm != "ddpg" else [policy.actor.optimizer, policy.critic.optimizer]
    for optimizer in optimizers:
        assert isinstance(optimizer, torch.optim.Adam) and optimizer.defaults["fused"] is True
        # SB3's PPO default (eps 1e-5) survives, and DDPG keeps Table II's weight decay
        assert optimizer.defaults["eps"] == (1e-5 if algorithm == "ppo" else 1e-8)
        assert optimizer.defaults["weight_decay"] == (1e-4 if algorithm == "ddpg" else 0.0)
    venv.close()


def test_train_benchmark_ceilings_follow_from_the_measured_shares():
    import importlib.util

    spec = importlib.util.spec_from_file_location("bench_train", ROOT / "benchmarks" / "bench_train.py")
    assert spec is not None and spec.loader is not None
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    # 150 env steps/s with 75 % of the time in updates and 15 % in env steps: 150 / 0.9 and 150 / 0.75
    caps = bench.ceilings({"rate": 150.0, "update_share": 0.75, "env_share": 0.15})
    assert caps == {"ceiling_free_acting": 166.7, "ceiling_updates": 200.0}
    assert bench.ceilings({"rate": 800.0, "update_share": 0.0, "env_share": 0.4}) == {}
