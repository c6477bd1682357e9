"""The voxel features extractor: shapes, gradients, observed velocity, the unpadded variant."""

from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

from uav_mujoco import UavNavEnv  # noqa: E402
from uav_mujoco.agents.extractor import VoxelExtractor  # noqa: E402
from uav_mujoco.agents.factory import ALGORITHM_CLASSES  # noqa: E402
from uav_mujoco.agents.preset import AgentPreset  # noqa: E402
from uav_mujoco.env.sensor import MapConfig  # noqa: E402
from uav_mujoco.errors import ConfigError  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "training" / "run_curriculum.py"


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
