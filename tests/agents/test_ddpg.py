"""DDPG's variants (shared extractor, TD3 options) and the optimizers every model gets."""

from pathlib import Path

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

from uav_mujoco.agents.preset import AgentPreset  # noqa: E402
from uav_mujoco.errors import ConfigError  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "training" / "run_curriculum.py"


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
