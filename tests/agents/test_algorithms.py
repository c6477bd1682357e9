"""The algorithm classes (one SB3 subclass each, one update loop each) and the hooks their terms plug into."""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

from stable_baselines3.common import policies  # noqa: E402
from stable_baselines3.dqn.policies import QNetwork  # noqa: E402
from stable_baselines3.td3.policies import Actor  # noqa: E402

from uav_mujoco.agents.algorithms import ALGORITHM_CLASSES, DDPGTwoRates, NavDDPG  # noqa: E402
from uav_mujoco.agents.factory import build_model, make_vec_env  # noqa: E402
from uav_mujoco.agents.preset import AgentPreset  # noqa: E402
from uav_mujoco.agents.terms import REMOVED, options, terms_of  # noqa: E402
from uav_mujoco.agents.terms.base import TrainingTerm  # noqa: E402
from uav_mujoco.errors import ConfigError  # noqa: E402

PACKAGE = Path(__file__).resolve().parents[2] / "uav_mujoco"
TINY = {"learning_starts": 40, "batch_size": 16, "buffer_size": 500}


def sb3_method_names() -> set[str]:
    """Every method name of SB3's policies, critics and networks (what an instance patch would replace)."""
    classes = [policies.ActorCriticPolicy, policies.ContinuousCritic, policies.BasePolicy, QNetwork, Actor]
    return {name for cls in classes for name, _ in inspect.getmembers(cls, callable) if not name.startswith("__")}


def test_no_sb3_method_is_replaced_on_an_instance_and_no_private_policy_name_is_touched():
    methods = sb3_method_names()
    found = []
    for path in PACKAGE.joinpath("agents").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            targets = node.targets if isinstance(node, (ast.Assign, ast.Delete)) else []
            for target in targets:
                for t in target.elts if isinstance(target, ast.Tuple) else [target]:
                    if isinstance(t, ast.Attribute) and t.attr in methods:
                        found.append(f"{path.name}:{node.lineno} sets .{t.attr}")
            if isinstance(node, ast.Attribute) and node.attr == "_get_action_dist_from_latent":
                found.append(f"{path.name}:{node.lineno} reads a private SB3 name")
    assert not found, found


def test_each_algorithm_has_one_update_loop_and_no_other_module_holds_one():
    loops = {}
    for path in PACKAGE.rglob("*.py"):
        source = path.read_text()
        for node in ast.walk(ast.parse(source)):
            if isinstance(node, ast.FunctionDef) and "optimizer.step()" in ast.get_source_segment(source, node):
                loops.setdefault(str(path.relative_to(PACKAGE)), []).append(node.name)
    assert loops == {"agents/algorithms/dqn.py": ["train"], "agents/algorithms/ddpg.py": ["train"]}, loops


def test_the_classes_are_named_after_their_algorithms_and_the_old_names_stay_aliases():
    assert {name: cls.__name__ for name, cls in ALGORITHM_CLASSES.items()} == {
        "ppo": "NavPPO",
        "dqn": "NavDQN",
        "ddpg": "NavDDPG",
    }
    assert DDPGTwoRates is NavDDPG


class PushActions(TrainingTerm):
    """A cost on the first action component above -1: the actor's hook must drive it down."""

    name = "push"

    def actor_cost(self, model, observations, actions):
        return 100.0 * (actions[:, :1] + 1.0) ** 2


class PullQ(TrainingTerm):
    """A loss pulling the first Q-value to 50: the DQN hook must add it to the TD loss."""

    name = "pull"

    def q_loss(self, model, q_values, batch):
        return ((q_values[:, 0] - 50.0) ** 2).mean()


class NoWeight(TrainingTerm):
    """Weights 0 on every transition: the critic must not move."""

    name = "no_weight"

    def critic_weights(self, model, batch):
        return torch.zeros(len(batch.rewards), 1)


def trained(algorithm: str, terms, steps: int = 200, **hyper):
    preset = AgentPreset.load(algorithm, "tuned").with_changes({"hyperparameters": {**TINY, **hyper}})
    venv = make_vec_env("perm1", preset, 0)
    model = build_model(preset, venv, 0)
    model.terms = tuple(terms)
    model.learn(total_timesteps=steps)
    return model, venv


def test_ddpg_actor_cost_is_taken_off_the_critics_value_in_the_actor_loss():
    batch_of = lambda m: m.replay_buffer.sample(64).observations  # noqa: E731
    plain, venv = trained("ddpg", [], critic_learning_rate=0.0, train_freq=10, gradient_steps=4)
    pushed, venv2 = trained("ddpg", [PushActions()], critic_learning_rate=0.0, train_freq=10, gradient_steps=4)
    with torch.no_grad():
        obs = batch_of(pushed)
        assert float(pushed.actor(obs)[:, 0].mean()) < float(plain.actor(obs)[:, 0].mean()) - 0.2
    venv.close(), venv2.close()


def test_ddpg_critic_weights_weigh_each_squared_td_error():
    model, venv = trained("ddpg", [NoWeight()], steps=60, weight_decay=0.0)
    before = {k: v.clone() for k, v in model.critic.state_dict().items()}
    model.train(gradient_steps=3, batch_size=16)
    assert all(torch.equal(v, model.critic.state_dict()[k]) for k, v in before.items())
    model.terms = ()
    model.train(gradient_steps=1, batch_size=16)
    assert any(not torch.equal(v, model.critic.state_dict()[k]) for k, v in before.items())
    venv.close()


def test_dqn_q_loss_is_added_to_the_td_loss():
    model, venv = trained("dqn", [PullQ()], steps=400, learning_rate=3e-3)
    obs = model.replay_buffer.sample(64).observations
    with torch.no_grad():
        assert float(model.q_net(obs)[:, 0].mean()) > 10.0  # the TD targets alone are a few units
    venv.close()


def test_a_preset_gets_the_terms_of_the_options_it_turns_on_in_the_registrys_order():
    ddpg = AgentPreset.load("ddpg", "tuned").with_changes(
        {
            "action_mode": "continuous",
            "env": {"observe_offset": True, "observe_velocity": True},
            "hyperparameters": {"occupancy_penalty": 30.0, "shield_target": 100.0, "prioritised_replay": 0.6},
        }
    )
    assert [t.name for t in terms_of(ddpg)] == ["prioritised_replay", "shield_target", "occupancy_penalty"]
    assert terms_of(AgentPreset.load("ppo", "tuned")) == () and terms_of(AgentPreset.load("dqn", "tuned")) == ()
    assert all(hasattr(option, name) for option in options() for name in ("FIELDS", "check"))


@pytest.mark.parametrize("table, name", [(t, n) for t, names in REMOVED.items() for n in names])
def test_a_removed_option_reads_as_off_at_its_default_and_is_refused_otherwise(table, name):
    algorithm = "ddpg" if name in ("occupancy_sphere", "occupancy_servo", "shield_target_margin") else "dqn"
    algorithm = "ppo" if name == "mask_cost" else algorithm
    algorithm = "ddpg" if table == "policy" else algorithm
    raw = AgentPreset.load(algorithm, "tuned").to_dict()
    off = REMOVED[table][name]
    raw[table] = {**raw[table], name: off}
    assert AgentPreset.from_dict(raw) == AgentPreset.load(algorithm, "tuned")  # an old policy.json
    on = (not off) if isinstance(off, bool) else off + 1
    raw[table] = {**raw[table], name: on}
    with pytest.raises(ConfigError, match=f"{table}.{name}={on!r} is refused: the option {name} was removed"):
        AgentPreset.from_dict(raw)
    with pytest.raises(ConfigError, match=f"the option {name} was removed"):  # a recipe's or --set's change
        AgentPreset.load(algorithm, "tuned").with_changes({table: {name: on}})
