"""Mixture stages (``perm2+perm6``: every episode draws one of the permutations) and runs started from a
saved model (``--init-from``)."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from tiny import TINY  # the small DQN settings every short training test uses

from uav_mujoco.agents.evaluation import evaluate
from uav_mujoco.agents.factory import ALGORITHM_CLASSES
from uav_mujoco.agents.preset import AgentPreset
from uav_mujoco.env.baselines import make_baseline
from uav_mujoco.env.mixture import MixedPermutationEnv
from uav_mujoco.env.nav_env import make_env
from uav_mujoco.errors import ConfigError
from uav_mujoco.training.run_config import RunConfig

SCRIPT = Path(__file__).resolve().parents[2] / "training" / "run_curriculum.py"


def _same_obs(a: dict, b: dict) -> bool:
    return all(np.array_equal(a[k], b[k]) for k in a)


def test_a_seeded_mixture_episode_is_its_permutations_own_episode():
    mixture = make_env("perm2+perm6", algorithm="dqn")
    assert isinstance(mixture, MixedPermutationEnv)
    drawn = []
    for seed in range(12):
        obs, info = mixture.reset(seed=seed)
        drawn.append(info["permutation"])
        alone = make_env(info["permutation"], algorithm="dqn")
        obs_alone, _ = alone.reset(seed=seed)
        assert _same_obs(obs, obs_alone)
        np.testing.assert_array_equal(mixture.unwrapped.episode.start, alone.unwrapped.episode.start)
        for action in (3, 7, 12, 20):
            step, step_alone = mixture.step(action), alone.step(action)
            assert _same_obs(step[0], step_alone[0]) and step[1:4] == step_alone[1:4]
            assert step[4]["permutation"] == info["permutation"]
            if step[2] or step[3]:
                break
        alone.close()
    assert set(drawn) == {"perm2", "perm6"}
    # the time limit is the drawn permutation's own: 100 steps in perm 2, 150 in perm 6
    limits = {name: env._max_episode_steps for name, env in zip(mixture.names, mixture.envs)}
    assert limits == {"perm2": 100, "perm6": 150}


def test_unseeded_mixture_resets_continue_a_reproducible_stream():
    def stream(env):
        env.reset(seed=3)
        out = []
        for _ in range(8):
            obs, info = env.reset()
            out.append((info["permutation"], obs["goal"].tobytes()))
        return out

    a, b = make_env("perm1+perm3+perm5", algorithm="ppo"), make_env("perm1+perm3+perm5", algorithm="ppo")
    first = stream(a)
    assert first == stream(b)
    assert len({name for name, _ in first}) >= 2
    assert len({goal for _, goal in first}) == 8  # every episode a new one


def test_baselines_fly_a_mixture_with_their_known_results():
    env = make_env("perm1+perm2", algorithm="dqn")
    astar = make_baseline("astar", env)
    result = evaluate(astar, env, 8, 5_000_000, astar.reset)
    assert result.success_rate == 1.0 and result.spl == pytest.approx(1.0, abs=0.01)
    greedy = make_baseline("greedy", env)
    assert evaluate(greedy, env, 8, 5_000_000).episodes == 8


@pytest.mark.parametrize(
    "stages,message",
    [
        (("perm2+perm9",), "stage='perm2+perm9' is invalid: 'perm9' in it must be one of perm1"),
        (("perm2+",), "stage='perm2+' is invalid"),
        (("perm7",), "stage='perm7' is invalid: must be one of perm1"),
    ],
)
def test_bad_mixture_names_are_refused_naming_the_part(stages, message):
    with pytest.raises(ConfigError, match=message.replace("+", r"\+").replace("(", r"\(")):
        RunConfig(stages=stages)


def test_mixture_parts_must_share_their_spaces():
    with pytest.raises(ConfigError, match="observation or action spaces differ"):
        MixedPermutationEnv(
            [make_env("perm1", algorithm="dqn"), make_env("perm2", algorithm="ddpg")], ("perm1", "perm2")
        )


def _curriculum(tmp_path: Path, name: str, stages: str, *extra: str) -> subprocess.CompletedProcess:
    cmd = [
        sys.executable,
        str(SCRIPT),
        "--algo",
        "dqn",
        "--stages",
        stages,
        "--steps-per-stage",
        "200",
        "--eval-freq",
        "100",
        "--eval-episodes",
        "3",
        "--no-progress",
        "--no-compare",
        "--no-video",
        "--torch-threads",
        "1",
        "--run-dir",
        str(tmp_path / name),
        *TINY["dqn"],
        *extra,
    ]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=tmp_path)


def test_a_mixture_stage_started_from_a_saved_model(tmp_path):
    first = _curriculum(tmp_path, "a", "perm1")
    assert first.returncode == 0, first.stderr[-3000:]
    source = tmp_path / "a" / "dqn" / "stage1_perm1" / "final_model.zip"
    second = _curriculum(tmp_path, "b", "perm1+perm2", "--init-from", str(source))
    assert second.returncode == 0, second.stderr[-3000:]
    rows = (tmp_path / "b" / "dqn" / "eval.csv").read_text().splitlines()[1:]
    # the step count carries on from the source model's 200 steps
    assert [int(r.split(",")[3]) for r in rows] == [300, 400]
    assert {r.split(",")[2] for r in rows} == {"perm1+perm2"}
    export = subprocess.run(
        [sys.executable, str(SCRIPT.parent / "export_policy.py"), str(tmp_path / "b"), "--algo", "dqn", "--out", "p"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert export.returncode == 0, export.stderr
    meta = json.loads((tmp_path / "p" / "policy.json").read_text())
    assert meta["init_from"]["path"] == str(source) and meta["timesteps"] == 400
    levels = json.loads((tmp_path / "b" / "baselines.json").read_text())
    assert levels["perm1+perm2"]["astar"]["success_rate"] == 1.0
    # the stage started from the source's weights: its first checkpoint differs from them by training only
    start = ALGORITHM_CLASSES["dqn"].load(source, device="cpu").policy.state_dict()
    changed = ["--set", "dqn.hyperparameters.exploration_final_eps=0.33", "--set", "dqn.hyperparameters.gamma=0.9"]
    changed += ["--set", "dqn.hyperparameters.gradient_steps_continued=2"]
    again = _curriculum(tmp_path, "c", "perm2", "--init-from", str(source), "--steps-per-stage", "20", *changed)
    assert again.returncode == 0, again.stderr[-3000:]
    # 20 more steps trained the online network (learning_starts=50 < 200); the target network copies it
    # only every 250 steps, so it still holds the source's weights exactly
    ended = ALGORITHM_CLASSES["dqn"].load(tmp_path / "c" / "dqn" / "stage1_perm2" / "final_model.zip", device="cpu")
    target = {k: v for k, v in ended.policy.state_dict().items() if k.startswith("q_net_target")}
    assert target and all(torch.equal(v, start[k]) for k, v in target.items())
    # the continued stage trains under its own run's hyperparameters, not the ones stored in the source
    origin = ALGORITHM_CLASSES["dqn"].load(source, device="cpu")
    assert (origin.exploration_final_eps, origin.gamma) != (0.33, 0.9)
    assert (ended.exploration_final_eps, ended.gamma) == (0.33, 0.9)
    assert (origin.gradient_steps, ended.gradient_steps) == (1, 2)  # trained weights: the continued schedule
    assert ended.exploration_schedule(0.0) == pytest.approx(0.33)


def test_a_run_from_a_saved_model_trains_with_its_own_seed(tmp_path):
    first = _curriculum(tmp_path, "a", "perm1")
    assert first.returncode == 0, first.stderr[-3000:]
    source = tmp_path / "a" / "dqn" / "stage1_perm1" / "final_model.zip"  # trained with seed 0
    ended = {}
    for seed in (0, 1):
        run = _curriculum(tmp_path, f"s{seed}", "perm2", "--init-from", str(source), "--steps-per-stage", "40",
                          "--seed", str(seed))  # fmt: skip
        assert run.returncode == 0, run.stderr[-3000:]
        ended[seed] = ALGORITHM_CLASSES["dqn"].load(tmp_path / f"s{seed}" / "dqn" / "stage1_perm2" / "final_model.zip")
    assert (ended[0].seed, ended[1].seed) == (0, 1)  # SB3's load would give both the source's seed, 0
    online = [{k: v for k, v in m.policy.state_dict().items() if k.startswith("q_net.")} for m in ended.values()]
    assert not all(torch.equal(v, online[1][k]) for k, v in online[0].items())  # other episodes, other updates


def _checked(**fields) -> RunConfig:
    config = RunConfig(**fields)  # construction reads no file
    config.check_init_from()
    return config


def test_init_from_is_checked_where_it_enters(tmp_path):
    first = _curriculum(tmp_path, "a", "perm1")
    assert first.returncode == 0, first.stderr[-3000:]
    source = str(tmp_path / "a" / "dqn" / "stage1_perm1" / "final_model.zip")
    with pytest.raises(ConfigError, match="is a dqn model: it cannot start a ppo run"):
        _checked(algorithms=("ppo",), init_from=source)
    with pytest.raises(ConfigError, match="a model starts one algorithm's run"):
        _checked(algorithms=("ppo", "dqn"), init_from=source)
    RunConfig(algorithms=("dqn",), init_from=str(tmp_path / "missing.zip"))  # no I/O at construction
    with pytest.raises(ConfigError, match="no such file"):
        _checked(algorithms=("dqn",), init_from=str(tmp_path / "missing.zip"))
    other = _curriculum(tmp_path, "b", "perm2", "--init-from", source, "--map-channels", "occupancy")
    assert other.returncode == 2
    assert "does not fit this run's dqn envs (the observation differs in ['map']" in other.stderr
    # a channel added to the source's own (named in its run folder's config.json) starts at zero weights
    channels = json.loads((tmp_path / "a" / "config.json").read_text())["presets"]["dqn"]["map_channels"]
    wider = ",".join(["movers_previous", *channels])
    flags = ["--init-from", source, "--map-channels", wider, "--steps-per-stage", "20"]
    added = _curriculum(tmp_path, "w", "perm3", *flags)
    assert added.returncode == 0, added.stderr[-3000:]
    assert "init_from: the observation adds map:movers_previous" in added.stdout
    # its weights keep their own network: a preset asking for another one is refused, not ignored
    for change, message in (
        ({"conv2_padding": 0}, "built with policy.conv2_padding=1, this run's preset asks policy.conv2_padding=0"),
        (
            {"net_arch": [64, 64]},
            "built with policy.net_arch=[128, 128], this run's preset asks policy.net_arch=[64, 64]",
        ),
    ):
        preset = AgentPreset.load("dqn").with_changes({"policy": change})
        with pytest.raises(ConfigError, match=re.escape(message)):
            _checked(algorithms=("dqn",), init_from=source, presets={"dqn": preset})
    _checked(
        algorithms=("dqn",),
        init_from=source,
        presets={"dqn": AgentPreset.load("dqn").with_changes({"policy": {"conv2_padding": 1}})},
    )
