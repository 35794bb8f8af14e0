"""The batched `DataDistributionEnv.step` against the per-robot numpy reference of the original
(`swarmgnn.bench.aoi_reference`): on random cases every environment of the batch, copied into its
own reference, gives the same buffers (all 7 fields, exactly), clock and AoI step after step; and one
three-robot step worked out by hand."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from swarmgnn.bench.aoi_reference import ReferenceAoIEnv
from swarmgnn.envs.data_distribution import DataDistributionEnv
from swarmgnn.envs.data_distribution.buffers import empty_buffers
from swarmgnn.envs.data_distribution.slots import slot_of_target

B = 3
WARMUP, STEPS = 4, 12


def _targets(rng: np.random.Generator, pos: np.ndarray, silent: float) -> np.ndarray:
    """`[B, N]` addressees: -1 (or the own index) with probability `silent`, else one of the 3 nearest
    robots or a uniformly random one (`pos [B, N, 2]`)."""
    b, n, _ = pos.shape
    dist = np.linalg.norm(pos[:, :, None] - pos[:, None], axis=-1)
    dist[:, np.arange(n), np.arange(n)] = np.inf
    near = np.argsort(dist, axis=-1)[..., : min(3, n - 1)]
    pick = near[np.arange(b)[:, None], np.arange(n)[None], rng.integers(0, near.shape[-1], size=(b, n))]
    targets = np.where(rng.random((b, n)) < 0.5, pick, rng.integers(0, n, size=(b, n)))
    quiet = rng.random((b, n)) < silent
    own = np.broadcast_to(np.arange(n), (b, n))
    return np.where(quiet, np.where(rng.random((b, n)) < 0.5, -1, own), targets)


def _slots(targets: np.ndarray, levels: np.ndarray, n_levels: int) -> torch.Tensor:
    return slot_of_target(torch.as_tensor(targets), n_levels, torch.as_tensor(levels))


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("n_agents", [3, 7, 40])
@pytest.mark.parametrize("protocol", ["two_way", "push"])
@pytest.mark.parametrize("eavesdropping", [True, False])
def test_batched_step_matches_the_per_robot_reference(seed, n_agents, protocol, eavesdropping):
    power_levels = (1.0,) if seed < 2 else (0.5, 3.0)
    n_levels = len(power_levels)
    env = DataDistributionEnv(
        B,
        n_agents,
        seed=seed,
        max_steps=1000,
        power_levels=power_levels,
        protocol=protocol,
        eavesdropping=eavesdropping,
    )
    env.reset(seed=seed)
    rng = np.random.default_rng(100 + seed)
    pos = env.pos.double().numpy()
    for _ in range(WARMUP):  # start the references from buffers with history
        env.step(_slots(_targets(rng, pos, 0.6), rng.integers(0, n_levels, size=(B, n_agents)), n_levels))
    refs = [ReferenceAoIEnv.from_env(env, b) for b in range(B)]
    received = {"direct": 0, "eavesdropped": 0, "responses": 0}
    for _ in range(STEPS):
        targets = _targets(rng, pos, 0.7)
        levels = rng.integers(0, n_levels, size=(B, n_agents))
        result = env.step(_slots(targets, levels, n_levels))
        for b, ref in enumerate(refs):
            aoi = ref.step(targets[b], levels[b])
            np.testing.assert_array_equal(env.buffer[b].double().numpy(), ref.network_buffer)
            assert float(env.time[b]) == ref.timestep
            assert float(result.info["aoi"][b]) == pytest.approx(aoi, rel=1e-6, abs=1e-6)
            direct = np.array([len(r) > 0 for r in ref.successful_transmissions])
            np.testing.assert_array_equal(env.last_phases[0].delivered[b].numpy(), direct)
            received["direct"] += int(direct.sum())
            received["eavesdropped"] += 0 if ref.eavesdroppers is None else int(ref.eavesdroppers.sum())
            received["responses"] += sum(len(r) for r in ref.successful_responses or [])
    assert received["direct"] > 0
    assert (received["eavesdropped"] > 0) == eavesdropping
    assert (received["responses"] > 0) == (protocol == "two_way")


def test_one_step_by_hand():
    """Three robots on a line, 100 m apart, at full power (noise alone passes up to 250 m): robot 0
    addresses robot 1; robot 2 overhears the request, robot 1 answers and robot 2 overhears that too."""
    env = DataDistributionEnv(2, 3, seed=0, max_steps=10)
    env.reset(seed=0)
    state = env.get_state()
    state["pos"] = torch.tensor([[0.0, 0.0], [100.0, 0.0], [200.0, 0.0]]).expand(2, 3, 2).clone()
    state["buffer"] = empty_buffers(state["pos"], state["vel"])
    env.set_state(state)
    ref = ReferenceAoIEnv.from_env(env, 0)
    targets = np.array([1, -1, 2])  # robot 2 addresses itself: silent
    aoi = ref.step(targets)
    env.step(slot_of_target(torch.as_tensor(targets).expand(2, 3), 1))

    expected = np.zeros((3, 3, 7))
    expected[..., 1] = -1.0
    expected[np.arange(3), np.arange(3), 0] = 1.0  # own entries at the clock
    expected[np.arange(3), np.arange(3), 2] = [0.0, 100.0, 200.0]
    expected[0, 1] = [1.0, 0.0, 100.0, 0, 0, 0, 0.5]  # the answer, parent: robot 0 itself
    expected[1, 0] = [0.5, 1.0, 0.0, 0, 0, 0, 0]  # the request
    expected[2, 0] = [0.5, 2.0, 0.0, 0, 0, 0, 0]  # overheard request; the answer's copy is no newer
    expected[2, 1] = [1.0, 2.0, 100.0, 0, 0, 0, 0]  # overheard answer
    expected[1, 1, 6] = expected[2, 2, 6] = 0.5  # silent robots stamp their own last contact
    np.testing.assert_array_equal(ref.network_buffer, expected)
    for b in range(2):
        np.testing.assert_array_equal(env.buffer[b].double().numpy(), expected)
    assert aoi == pytest.approx(3.0 / 9.0)
    assert float(env.step(torch.zeros(2, 3, dtype=torch.long)).info["aoi"][0]) == pytest.approx(ref.step(-np.ones(3)))
