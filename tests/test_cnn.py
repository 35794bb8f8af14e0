"""The `cnn` and `cnn_gnn` backbones: robots' images in, per-node embeddings out, inside actor_critic."""

import pytest
import torch

from swarmgnn.core.errors import ConfigError
from swarmgnn.core.spaces import ContinuousActions
from swarmgnn.graphs.entity import EntityGraphBuilder
from swarmgnn.models import build_backbone, build_model
from swarmgnn.models.actor_critic import actor_critic_config
from swarmgnn.models.cnn import CNNConfig, conv_size

FA, FL, S = 4, 3, 16  # robot and landmark feature widths, small images for speed
CHANNEL_SETS = [[8, 8, 8], [16, 16, 16], [16, 16, 8], [64, 32, 16]]
SPACE = ContinuousActions(2, -1.0, 1.0)


def observation(b: int, n: int, landmarks: int = 0, size: int = S, seed: int = 0, uint8: bool = True) -> dict:
    g = torch.Generator().manual_seed(seed)
    obs = {
        "agent_x": torch.randn(b, n, FA, generator=g),
        "agent_pos": torch.rand(b, n, 2, generator=g),
        "agent_image": torch.randint(0, 256, (b, n, 3, size, size), generator=g, dtype=torch.uint8),
    }
    if not uint8:
        obs["agent_image"] = obs["agent_image"].float() / 255
    if landmarks:
        obs["landmark_x"] = torch.randn(b, landmarks, FL, generator=g)
        obs["landmark_pos"] = torch.rand(b, landmarks, 2, generator=g)
    return obs


BUILDER = EntityGraphBuilder(agent_dim=FA, landmark_dim=FL)


def graph_of(obs: dict):
    return BUILDER(obs)


def cnn(**options):
    torch.manual_seed(0)
    return build_backbone("cnn", BUILDER.node_dim, BUILDER.edge_dim, {"image_size": S, **options})


def test_robot_rows_hold_their_own_image_embedding_and_landmarks_zeros():
    net = cnn()
    for landmarks in (0, 3):
        obs = observation(2, 4, landmarks)
        graph = graph_of(obs)
        out = net(graph)
        assert net.out_dim == 16 and out.shape == (graph.num_nodes, 16)
        own = net.encode(obs["agent_image"].reshape(8, 3, S, S)).reshape(2, 4, -1)
        assert torch.allclose(out[graph.agent_index], own)
        others = torch.ones(graph.num_nodes, dtype=torch.bool)
        others[graph.agent_index.reshape(-1)] = False
        assert int(others.sum()) == 2 * landmarks and (out[others] == 0).all()
        assert (out[graph.agent_index].abs() > 0).any()


def test_uint8_and_float_images_give_the_same_embedding():
    net = cnn()
    a = net(graph_of(observation(2, 3, 2, uint8=True)))
    b = net(graph_of(observation(2, 3, 2, uint8=False)))
    assert torch.allclose(a, b, atol=1e-6)


@pytest.mark.parametrize("kernel", [3, 5, 7])
@pytest.mark.parametrize("channels", CHANNEL_SETS, ids=lambda c: "c" + "_".join(map(str, c)))
def test_every_paper_setting_at_64_pixels(kernel, channels):
    net = build_backbone("cnn", 5, 3, {"channels": channels, "kernel": kernel})
    assert conv_size(conv_size(conv_size(64, kernel, 2), kernel, 2), kernel, 1) == 16  # 64 -> 32 -> 16 -> 16
    obs = observation(1, 2, size=64)
    images = obs["agent_image"].reshape(2, 3, 64, 64).float() / 255
    assert net.convs(images).shape == (2, channels[-1], 16, 16)
    assert net.linear[1].in_features == channels[-1] * 16 * 16
    assert net(graph_of(obs)).shape == (2, 16)


def test_presets_are_the_paper_channel_sets():
    assert [list(CNNConfig.presets[f"c{'_'.join(map(str, c))}"]["channels"]) for c in CHANNEL_SETS] == CHANNEL_SETS
    net = build_backbone("cnn", 5, 3, {"preset": "c64_32_16", "kernel": 5})
    assert [m.out_channels for m in net.convs if isinstance(m, torch.nn.Conv2d)] == [64, 32, 16]


def test_bad_settings_name_the_field():
    with pytest.raises(ConfigError, match=r"model\.options\.kernel"):
        build_backbone("cnn", 5, 3, {"kernel": 4})
    with pytest.raises(ConfigError, match=r"model\.options\.strides"):
        build_backbone("cnn", 5, 3, {"strides": [2, 2]})


@pytest.mark.parametrize(
    ("actor", "field"),
    [
        ({"backbone": "cnn", "image_size": S}, "model.options.actor"),
        ({"backbone": "cnn_gnn", "cnn": {"image_size": S}, "gnn": {"hidden": [8]}}, "model.options.actor.cnn"),
    ],
)
def test_wrong_or_missing_images_raise_config_errors_naming_the_field(actor, field):
    net = build_model("actor_critic", BUILDER.node_dim, BUILDER.edge_dim, SPACE, {"actor": actor})
    with pytest.raises(ConfigError, match=rf"{field}\.image_size: is {S}, but the task's images are 32x32"):
        net.distribution_and_value(graph_of(observation(2, 3, 1, size=32)))
    obs = observation(2, 3, 1)
    del obs["agent_image"]
    with pytest.raises(ConfigError, match=r"task\.options\.image_obs: .*gives no images") as err:
        net.distribution_and_value(graph_of(obs))
    assert field in str(err.value)
    obs = observation(2, 3, 1)
    obs["agent_image"] = obs["agent_image"][:, :, :1]
    with pytest.raises(ConfigError, match=rf"{field}\.in_channels"):
        net.distribution_and_value(graph_of(obs))


@pytest.mark.parametrize(
    "actor",
    [
        {"backbone": "cnn", "image_size": S},
        {"backbone": "cnn_gnn", "cnn": {"image_size": S, "preset": "c16_16_8"}, "gnn": {"conv": "gatv2"}},
    ],
    ids=["cnn", "cnn_gnn"],
)
@pytest.mark.parametrize("landmarks", [0, 2])
def test_actor_critic_trains_through_the_convolutions(actor, landmarks):
    torch.manual_seed(0)
    options = {"actor": actor, "critic_mode": "mappo"}
    config = actor_critic_config(options)
    assert actor_critic_config(config.to_dict()) == config  # the checkpoint's plain options read back
    net = build_model("actor_critic", BUILDER.node_dim, BUILDER.edge_dim, SPACE, options)
    graph = graph_of(observation(3, 4, landmarks))
    dist, value = net.distribution_and_value(graph)
    assert dist.batch_shape[:2] == (3, 4) and value.shape == (3, 4)
    action = dist.sample()
    assert action.shape == (3, 4, 2)
    (dist.log_prob(action).sum() + value.square().sum()).backward()
    for backbone in (net.actor_backbone, net.critic_backbone):
        convs = backbone.convs if actor["backbone"] == "cnn" else backbone.cnn.convs
        grads = [m.weight.grad for m in convs if isinstance(m, torch.nn.Conv2d)]
        assert len(grads) == 3 and all(g is not None and g.abs().sum() > 0 for g in grads)


def test_cnn_gnn_passes_a_robots_image_to_its_neighbours():
    torch.manual_seed(0)
    net = build_backbone("cnn_gnn", BUILDER.node_dim, BUILDER.edge_dim, {"cnn": {"image_size": S}}).eval()
    assert net.gnn.convs[0].in_channels == BUILDER.node_dim + 16 and net.out_dim == 32
    obs = observation(1, 3, 2)
    base = net(graph_of(obs))
    obs["agent_image"] = obs["agent_image"].clone()
    obs["agent_image"][0, 2] = 255 - obs["agent_image"][0, 2]
    moved = net(graph_of(obs))
    assert not torch.allclose(base[0], moved[0])  # robot 0 hears robot 2's image (full topology)
    cnn_part = net.cnn(graph_of(obs))
    assert (cnn_part[3:] == 0).all()  # landmark nodes get zeros appended


def test_cnn_gnn_permuting_robots_permutes_outputs():
    torch.manual_seed(0)
    net = build_backbone("cnn_gnn", BUILDER.node_dim, BUILDER.edge_dim, {"cnn": {"image_size": S}}).eval()
    obs = observation(2, 5)
    perm = torch.randperm(5, generator=torch.Generator().manual_seed(1))
    permuted = {k: v[:, perm] for k, v in obs.items()}
    with torch.no_grad():
        out = net(graph_of(obs)).reshape(2, 5, -1)
        out_perm = net(graph_of(permuted)).reshape(2, 5, -1)
    assert torch.allclose(out[:, perm], out_perm, atol=1e-5)
