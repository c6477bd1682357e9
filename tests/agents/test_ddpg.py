"""DDPG's TD3 options and the optimizers every model gets."""

from pathlib import Path

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

from uav_mujoco.agents.preset import AgentPreset  # noqa: E402
from uav_mujoco.errors import ConfigError  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "training" / "run_curriculum.py"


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
