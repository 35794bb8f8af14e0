"""The data-distribution task (Learning Connectivity in Distributed Robot Teams): the SINR radio
against a hand computation, collisions and eavesdropping, the two-way protocol's timestamps, buffer
merges and the trees they build, the age of information, the three communication baselines, the
buffer-tree observation graph, and the env's episodes, state and mobility."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from scipy.sparse.csgraph import connected_components
from scipy.sparse.csgraph import minimum_spanning_tree as scipy_mst

from swarmgnn.core.errors import ConfigError
from swarmgnn.core.spaces import EdgeChoiceActions
from swarmgnn.envs.data_distribution.buffers import (
    FIELDS,
    LAST_CONTACT,
    PARENT,
    TIMESTAMP,
    VX,
    X,
    age_of_information,
    empty_buffers,
    merge,
    tree_depth,
)
from swarmgnn.envs.data_distribution.env import DataDistributionEnv
from swarmgnn.envs.data_distribution.radio import Radio, reaches, transmit
from swarmgnn.envs.data_distribution.slots import slot_of_target, target_of_slot
from swarmgnn.envs.registry import make_task, task_spec
from swarmgnn.experts import EXPERTS
from swarmgnn.experts.communication import (
    BestResponseExpert,
    MSTExpert,
    RandomFloodingExpert,
    RoundRobinExpert,
    SchedulerExpert,
    minimum_spanning_tree,
    peel_parents,
)

RADIO = Radio()
RADIO_CONSTANTS = (RADIO.noise_mw, RADIO.threshold)


# --- helpers ---------------------------------------------------------------------------------
def hand_path_loss_db(d: float) -> float:
    """Free-space path loss at 2.4 GHz, exponent 2 (the paper's formula)."""
    return 20.0 * math.log10(d) + 20.0 * math.log10(2.4e9) - 147.55


def hand_full_power_mw() -> float:
    """Full power: 1 dB over -50 dBm noise at 250 m."""
    return 10.0 ** ((hand_path_loss_db(250.0) + 1.0 - 50.0) / 10.0)


def hand_reaches(xy: list[tuple[float, float]], power_mw: list[float]) -> np.ndarray:
    """`[i, j]` whether i's signal passes the 1 dB SINR test at j (silent robots: power 0)."""
    n = len(xy)
    gain = np.zeros((n, n))
    for i in range(n):
        for j in range(n):
            if i != j:
                gain[i, j] = 10.0 ** (-hand_path_loss_db(math.dist(xy[i], xy[j])) / 10.0)
    noise = 10.0 ** (-50.0 / 10.0)
    ok = np.zeros((n, n), dtype=bool)
    for i in range(n):
        for j in range(n):
            signal = gain[i, j] * power_mw[i]
            interference = sum(gain[k, j] * power_mw[k] for k in range(n) if k not in (i, j))
            if signal > 0:
                ok[i, j] = 10.0 * math.log10(signal / (noise + interference)) >= 1.0
    return ok


def pos_of(xy: list[tuple[float, float]]) -> torch.Tensor:
    return torch.tensor([xy], dtype=torch.float32)


def targets(*row: int) -> torch.Tensor:
    return torch.tensor([row], dtype=torch.long)


def full_power(n: int) -> torch.Tensor:
    return torch.full((1, n), RADIO.power_mw(1.0), dtype=torch.float64)


def placed_env(xy: list[tuple[float, float]], **kwargs) -> DataDistributionEnv:
    """A one-environment env with its robots at `xy` (at rest, fresh buffers, time 0)."""
    env = DataDistributionEnv(num_envs=1, n_agents=len(xy), **kwargs)
    env.reset()
    state = env.get_state()
    pos = pos_of(xy)
    vel = torch.zeros_like(pos)
    state.update(pos=pos, vel=vel, buffer=empty_buffers(pos, vel))
    env.set_state(state)
    return env


def address(env: DataDistributionEnv, *row: int) -> torch.Tensor:
    """The slots by which robot i addresses `row[i]` (-1: silent) at the first power level."""
    return slot_of_target(targets(*row), len(env.power_levels))


# --- radio -----------------------------------------------------------------------------------
def test_full_power_and_gains_match_the_hand_formula():
    assert RADIO.full_power_dbm == pytest.approx(39.01, abs=0.01)
    assert RADIO.power_mw(1.0) == pytest.approx(hand_full_power_mw(), rel=1e-12)
    assert RADIO.power_mw(0.25) == pytest.approx(0.25 * hand_full_power_mw(), rel=1e-12)
    assert RADIO.noise_mw == pytest.approx(1e-5) and RADIO.threshold == pytest.approx(10**0.1)
    xy = [(0.0, 0.0), (200.0, 0.0), (500.0, 0.0)]
    gain = RADIO.gain(pos_of(xy))[0]
    assert gain.dtype == torch.float64 and torch.all(gain.diagonal() == 0)
    for i, j in [(0, 1), (0, 2), (1, 2), (2, 0)]:
        want = 10.0 ** (-hand_path_loss_db(math.dist(xy[i], xy[j])) / 10.0)
        assert float(gain[i, j]) == pytest.approx(want, rel=1e-9)


def test_sinr_of_three_robots_against_a_hand_computation():
    # Robot 0 -> 1 at 200 m passes alone (SNR 1.94 dB) but robot 2 transmitting 300 m from robot 1
    # drowns it: SINR = 1.5625 g / (1 + 0.694 g) with g = 10^0.1 -> 0.21 dB < 1 dB.
    xy = [(0.0, 0.0), (200.0, 0.0), (500.0, 0.0)]
    gain = RADIO.gain(pos_of(xy))
    full = hand_full_power_mw()
    for power in ([full, 0.0, full], [full, 0.0, 0.0], [full, full, 0.0], [0.0, full, full], [full, full, full]):
        got = reaches(gain, torch.tensor([power], dtype=torch.float64), RADIO.noise_mw, RADIO.threshold)[0]
        np.testing.assert_array_equal(got.numpy(), hand_reaches(xy, power), err_msg=str(power))
    both = reaches(gain, torch.tensor([[full, 0.0, full]], dtype=torch.float64), RADIO.noise_mw, RADIO.threshold)[0]
    assert not bool(both[0, 1])  # the interference case
    alone = reaches(gain, torch.tensor([[full, 0.0, 0.0]], dtype=torch.float64), RADIO.noise_mw, RADIO.threshold)[0]
    assert bool(alone[0, 1]) and not bool(alone[0, 2])  # 200 m passes, 500 m does not
    # The same SINR from the path-loss formula, and from the package's gains and powers.
    g = [10.0 ** (-hand_path_loss_db(d) / 10.0) for d in (200.0, 300.0)]
    sinr_db = 10 * math.log10(g[0] * full / (1e-5 + g[1] * full))
    assert sinr_db == pytest.approx(10 * math.log10(1.5625 * 10**0.1 / (1 + (250 / 300) ** 2 * 10**0.1)))
    assert sinr_db == pytest.approx(0.21, abs=0.005)
    power = RADIO.power_mw(1.0)
    package_sinr = float(gain[0, 0, 1] * power / (RADIO.noise_mw + gain[0, 2, 1] * power))
    assert 10 * math.log10(package_sinr) == pytest.approx(sinr_db, abs=1e-9)


@pytest.mark.parametrize(("distance", "passes"), [(240.0, True), (249.0, True), (251.0, False), (260.0, False)])
def test_full_power_range_alone(distance, passes):
    phase = transmit(RADIO.gain(pos_of([(0.0, 0.0), (distance, 0.0)])), full_power(2), targets(1, -1), *RADIO_CONSTANTS)
    assert bool(phase.delivered[0, 0]) is passes
    assert int(phase.sender[0, 1]) == (0 if passes else -1)
    # Four times the power doubles the range (exponent 2).
    far = RADIO.gain(pos_of([(0.0, 0.0), (2 * distance, 0.0)]))
    phase = transmit(far, 4 * full_power(2), targets(1, -1), *RADIO_CONSTANTS)
    assert bool(phase.delivered[0, 0]) is passes


def test_collision_at_a_receiver():
    gain = RADIO.gain(pos_of([(-100.0, 0.0), (0.0, 0.0), (100.0, 0.0)]))
    both = transmit(gain, full_power(3), targets(1, -1, 1), *RADIO_CONSTANTS)
    assert not bool(both.delivered.any())
    assert both.sender.tolist() == [[-1, -1, -1]] and not bool(both.direct.any())
    one = transmit(gain, full_power(3), targets(1, -1, -1), *RADIO_CONSTANTS)
    assert one.delivered.tolist() == [[True, False, False]]
    assert int(one.sender[0, 1]) == 0 and bool(one.direct[0, 1])
    # Robot 2 overhears robot 0 at 200 m now that it is silent.
    assert int(one.sender[0, 2]) == 0 and not bool(one.direct[0, 2])


def test_eavesdropping():
    # 0 -> 1 at 100 m; robot 2 is 100 m from robot 0; robot 3 is far away.
    xy = [(0.0, 0.0), (100.0, 0.0), (-100.0, 0.0), (-2000.0, 0.0)]
    gain = RADIO.gain(pos_of(xy))
    phase = transmit(gain, full_power(4), targets(1, -1, -1, -1), *RADIO_CONSTANTS)
    assert phase.sender.tolist() == [[-1, 0, 0, -1]]
    assert phase.direct.tolist() == [[False, True, False, False]]
    deaf = transmit(gain, full_power(4), targets(1, -1, -1, -1), *RADIO_CONSTANTS, eavesdropping=False)
    assert deaf.sender.tolist() == [[-1, 0, -1, -1]]
    # Robot 2 transmits (to the far robot 3, which it does not reach): robot 0's signal still
    # passes the SINR test at robot 2, but a transmitting robot does not eavesdrop.
    busy = transmit(gain, full_power(4), targets(1, -1, 3, -1), *RADIO_CONSTANTS)
    ok = reaches(gain, full_power(4) * torch.tensor([[1.0, 0.0, 1.0, 0.0]], dtype=torch.float64), 1e-5, 10**0.1)
    assert bool(ok[0, 0, 2]) and bool(ok[0, 0, 1])
    assert busy.sender.tolist() == [[-1, 0, -1, -1]]
    assert busy.delivered.tolist() == [[True, False, False, False]]


def test_half_duplex_addressee_that_transmits_hears_nothing():
    gain = RADIO.gain(pos_of([(0.0, 0.0), (100.0, 0.0), (-2000.0, 0.0)]))
    # 0 -> 1 while 1 -> 2 (out of range): full duplex 1 still receives; half duplex it does not.
    assert transmit(gain, full_power(3), targets(1, 2, -1), *RADIO_CONSTANTS).delivered.tolist() == [
        [True, False, False]
    ]
    half = transmit(gain, full_power(3), targets(1, 2, -1), *RADIO_CONSTANTS, half_duplex=True)
    assert not bool(half.delivered.any()) and int(half.sender[0, 1]) == -1


# --- protocol and buffers --------------------------------------------------------------------
def test_two_way_reply_carries_both_stamps():
    env = placed_env([(0.0, 0.0), (100.0, 0.0)])
    result = env.step(address(env, 1, -1))
    buf = env.buffer[0]
    assert float(env.time[0]) == 1.0
    # Phase 1 at t = 0.5: robot 1 gets robot 0's entry stamped 0.5, relayed by itself.
    assert float(buf[1, 0, TIMESTAMP]) == 0.5 and float(buf[1, 0, PARENT]) == 1.0
    # Phase 2 at t = 1.0: robot 1's answer carries its own entry stamped 1.0.
    assert float(buf[0, 1, TIMESTAMP]) == 1.0 and float(buf[0, 1, PARENT]) == 0.0
    assert buf[0, 1, X : X + 2].tolist() == [100.0, 0.0]
    assert buf[0, 0, TIMESTAMP] == buf[1, 1, TIMESTAMP] == 1.0  # own entries at the current time
    assert float(buf[0, 0, PARENT]) == float(buf[1, 1, PARENT]) == -1.0
    assert float(buf[0, 1, LAST_CONTACT]) == 0.5  # robot 0's attempt to reach 1, at phase 1
    assert [p.delivered.tolist() for p in env.last_phases] == [[[True, False]], [[False, True]]]
    # AoI at t = 1: ages 0, 0 (robot 0) and 0.5, 0 (robot 1).
    assert float(result.info["aoi"][0]) == pytest.approx(0.125)

    # The answer goes out at the request's power: a silent robot's own level (a quarter of full
    # power: 125 m) would not carry 200 m.
    far = placed_env([(0.0, 0.0), (200.0, 0.0)], power_levels=(0.25, 1.0))
    far.step(slot_of_target(targets(1, -1), 2, torch.tensor([[1, 0]])))  # robot 1 at slot 0
    assert [p.delivered.tolist() for p in far.last_phases] == [[[True, False]], [[False, True]]]
    assert float(far.buffer[0, 0, 1, TIMESTAMP]) == 1.0
    far = placed_env([(0.0, 0.0), (200.0, 0.0)], power_levels=(0.25, 1.0))
    far.step(slot_of_target(targets(1, -1), 2, 0))  # a quarter of full power: no request arrives
    assert [p.delivered.tolist() for p in far.last_phases] == [[[False, False]], [[False, False]]]
    assert float(far.buffer[0, 0, 1, TIMESTAMP]) == float(far.buffer[0, 1, 0, TIMESTAMP]) == 0.0

    push = placed_env([(0.0, 0.0), (100.0, 0.0)], protocol="push")
    push.step(address(push, 1, -1))
    buf = push.buffer[0]
    assert float(push.time[0]) == 0.5 and len(push.last_phases) == 1
    assert float(buf[1, 0, TIMESTAMP]) == 0.5 and float(buf[1, 0, PARENT]) == 1.0
    assert float(buf[0, 1, TIMESTAMP]) == 0.0 and float(buf[0, 1, PARENT]) == -1.0  # no reply


def test_merge_keeps_the_newest_entry_and_copies_parents():
    n = 5
    buf = empty_buffers(torch.zeros(1, n, 2), torch.zeros(1, n, 2))
    buf[..., TIMESTAMP] = 0.0
    for i in range(n):
        buf[0, i, i, TIMESTAMP] = 4.0
    # Robot 1 (the sender): entry 2 at t = 2 via itself, entry 3 at t = 3 via robot 2.
    buf[0, 1, 2, [TIMESTAMP, PARENT, X]] = torch.tensor([2.0, 1.0, 20.0])
    buf[0, 1, 3, [TIMESTAMP, PARENT, X]] = torch.tensor([3.0, 2.0, 30.0])
    buf[0, 1, 0, [TIMESTAMP, PARENT, X]] = torch.tensor([1.0, 1.0, 10.0])
    buf[0, 1, 3, LAST_CONTACT] = 7.0
    # Robot 0 (a receiver): a newer entry 2 (t = 2.5, its own contact), an older entry 3 (t = 1).
    buf[0, 0, 2, [TIMESTAMP, PARENT, X]] = torch.tensor([2.5, 0.0, 25.0])
    buf[0, 0, 3, [TIMESTAMP, PARENT, X]] = torch.tensor([1.0, 0.0, 15.0])
    # Entry 4 at the same time in both (via 2 in robot 1, via 0 in robot 0): not newer, not copied.
    buf[0, 1, 4, [TIMESTAMP, PARENT, X]] = torch.tensor([2.0, 2.0, 40.0])
    buf[0, 0, 4, [TIMESTAMP, PARENT, X]] = torch.tensor([2.0, 0.0, 41.0])
    # Robot 0 hears robot 1 and robot 1 hears robot 0 in the same phase; the others hear nothing.
    out = merge(buf.clone(), torch.tensor([[1, 0, -1, -1, -1]]))  # (merge may write in place)
    r0 = out[0, 0]
    assert r0[2, [TIMESTAMP, PARENT, X]].tolist() == [2.5, 0.0, 25.0]  # kept its newer own copy
    assert r0[3, [TIMESTAMP, PARENT, X]].tolist() == [3.0, 2.0, 30.0]  # took 1's, with 1's parent field
    assert r0[1, [TIMESTAMP, PARENT]].tolist() == [4.0, 0.0]  # the sender hangs under the receiver
    assert r0[0, [TIMESTAMP, PARENT]].tolist() == [4.0, -1.0]  # its own entry is untouched
    assert r0[4, [TIMESTAMP, PARENT, X]].tolist() == [2.0, 0.0, 41.0]  # equally new: its own
    assert float(r0[3, LAST_CONTACT]) == 0.0  # last_contact is not copied
    # Robot 1 read robot 0's buffer as it was before the phase (entry 3 at t = 1 < 3: kept its own).
    r1 = out[0, 1]
    assert r1[3, [TIMESTAMP, PARENT, X]].tolist() == [3.0, 2.0, 30.0]
    assert r1[2, [TIMESTAMP, PARENT, X]].tolist() == [2.5, 0.0, 25.0]  # 0's newer entry 2, parent 0
    assert r1[0, [TIMESTAMP, PARENT]].tolist() == [4.0, 1.0]
    assert torch.equal(out[0, 2:], buf[0, 2:])


@pytest.mark.parametrize("eavesdropping", [True, False])
def test_messages_down_a_chain_build_a_tree(eavesdropping):
    # 0 - 1 - 2 - 3, 200 m apart: only neighbours hear each other.
    env = placed_env([(200.0 * k, 0.0) for k in range(4)], eavesdropping=eavesdropping)
    for sender in range(3):
        row = [-1] * 4
        row[sender] = sender + 1
        env.step(address(env, *row))
        assert env.last_phases[0].delivered[0].tolist() == [k == sender for k in range(4)]
    buf = env.buffer[0]
    assert buf[3, :, PARENT].tolist() == [1.0, 2.0, 3.0, -1.0]
    assert buf[3, :, TIMESTAMP].tolist() == [0.5, 1.5, 2.5, 3.0]
    assert buf[3, :, X].tolist() == [0.0, 200.0, 400.0, 600.0]
    assert tree_depth(env.buffer)[0, 3].tolist() == [3, 2, 1, 0]
    # Robot 0 knows robot 1 directly (the first reply).
    assert float(buf[0, 1, PARENT]) == 0.0 and int(tree_depth(env.buffer)[0, 0, 1]) == 1
    # The observation graph's tree edges into robot 3's entries: 3 -> 2 -> 1 -> 0 (parent -> child).
    graph = env.graph_builder(env._observe())
    tree = graph.edge_index[:, ~graph.candidate]
    first = 4 + 3 * 4  # robot 3's first entry node

    def into(node: int) -> list[int]:
        return tree[0, tree[1] == node].tolist()

    assert [into(first + j) for j in range(4)] == [[first + 1], [first + 2], [first + 3], []]


def test_tree_depth_of_unknown_entries_is_zero():
    buf = empty_buffers(torch.zeros(2, 3, 2), torch.zeros(2, 3, 2))
    assert torch.equal(tree_depth(buf), torch.zeros(2, 3, 3, dtype=torch.long))


def test_age_of_information_by_hand():
    buf = torch.zeros(2, 2, 2, FIELDS)
    buf[0, ..., TIMESTAMP] = torch.tensor([[3.0, 1.0], [2.0, 3.0]])
    buf[1, ..., TIMESTAMP] = torch.tensor([[5.0, 0.0], [0.0, 5.0]])
    aoi = age_of_information(buf, torch.tensor([3.0, 5.0]))
    # env 0: ages 0, 2, 1, 0 -> 0.75; env 1: ages 0, 5, 5, 0 -> 2.5.
    assert aoi.tolist() == [0.75, 2.5]


# --- baselines -------------------------------------------------------------------------------
LINE = [(-200.0, 0.0), (0.0, 0.0), (200.0, 0.0)]


def line_state(env: DataDistributionEnv, step: int, batch: int = 1) -> dict[str, torch.Tensor]:
    state = dict(env.state())
    state["pos"] = pos_of(LINE).expand(batch, 3, 2).clone()
    state["step"] = torch.full((batch,), step, dtype=torch.long)
    return state


def test_round_robin_rotates_around_the_robot_nearest_the_origin():
    env = DataDistributionEnv(num_envs=2, n_agents=3, power_levels=(0.5, 1.0))
    expert = RoundRobinExpert(env.action_space)
    shifted = pos_of([(100.0, 0.0), (300.0, 0.0), (500.0, 0.0)])  # robot 0 nearest the origin
    expected = {0: ([1, -1, -1], [-1, 0, -1]), 1: ([-1, -1, 1], [-1, -1, 0])}
    for step in range(4):
        state = line_state(env, step, batch=2)
        state["pos"][1] = shifted[0]
        target, power = env.decode(expert.act(state))
        assert target.tolist() == list(expected[step % 2]), step
        assert torch.all(power[target >= 0] == RADIO.power_mw(1.0))  # the highest level


def test_mst_expert_addresses_its_parent():
    tree = minimum_spanning_tree(pos_of(LINE))
    assert tree[0].tolist() == [[False, True, False], [True, False, True], [False, True, False]]
    assert peel_parents(tree).tolist() == [[1, -1, 1]]
    env = DataDistributionEnv(num_envs=1, n_agents=3, power_levels=(0.5, 1.0))
    target, power = env.decode(MSTExpert(env.action_space, p=1.0).act(line_state(env, 0)))
    assert target.tolist() == [[1, -1, 1]]  # the root (robot 1) is silent
    assert torch.all(power[target >= 0] == RADIO.power_mw(1.0))
    silent, _ = env.decode(MSTExpert(env.action_space, p=0.0).act(line_state(env, 0)))
    assert silent.tolist() == [[-1, -1, -1]]
    # A chain of four: leaves peel first, then the lower of the last two.
    chain = minimum_spanning_tree(torch.tensor([[[0.0, 0.0], [100.0, 0.0], [250.0, 0.0], [450.0, 0.0]]]))
    assert peel_parents(chain).tolist() == [[1, 2, -1, 2]]


def test_random_flooding():
    b = 64
    env = DataDistributionEnv(num_envs=b, n_agents=3)
    slots = RandomFloodingExpert(env.action_space, p=0.0).act(line_state(env, 0, batch=b))
    assert torch.all(slots == 0)
    target, _ = env.decode(RandomFloodingExpert(env.action_space, p=1.0, seed=5).act(line_state(env, 0, batch=b)))
    pick = torch.randint(0, 3, (b, 3), generator=torch.Generator().manual_seed(5))
    assert torch.equal(target, torch.where(pick == torch.arange(3), -1, pick))
    for i in range(3):  # every other robot is addressed, and picking itself is silence
        assert set(target[:, i].tolist()) == {-1} | {j for j in range(3) if j != i}


@pytest.mark.parametrize("name", ["round_robin", "mst", "random_flooding"])
def test_registered_baselines_decode_to_their_targets(name):
    env = DataDistributionEnv(num_envs=1, n_agents=3, power_levels=(0.25, 1.0))
    expert = EXPERTS.get(name)(env.action_space, 0)
    slots = expert.act(line_state(env, 1))
    assert torch.all((slots >= 0) & (slots < env.action_space.max_candidates))
    target, _ = env.decode(slots)
    assert torch.equal(slot_of_target(target, 2, 1).where(target >= 0, 0), slots.where(target >= 0, 0))
    assert torch.equal(target_of_slot(slots, 2), target)


def hand_exchanges_delivered(xy: list[tuple[float, float]], target: list[int]) -> bool:
    """Whether every request i -> target[i] passes at full power with all requests on the air, and
    then every answer target[i] -> i with all answers on the air (hand SINR)."""
    n, p = len(xy), RADIO.power_mw(1.0)
    requests = hand_reaches(xy, [p if t >= 0 else 0.0 for t in target])
    answering = {t: i for i, t in enumerate(target) if t >= 0}
    answers = hand_reaches(xy, [p if j in answering else 0.0 for j in range(n)])
    return all(requests[i, t] for i, t in enumerate(target) if t >= 0) and all(
        answers[j, i] for j, i in answering.items()
    )


def test_scheduler_keeps_only_exchanges_that_pass_a_hand_sinr_and_fills_the_air():
    rng = np.random.default_rng(3)
    sizes = set()
    for _ in range(30):
        n = 6
        xy = [tuple(v) for v in rng.uniform(0.0, 700.0, (n, 2)).tolist()]
        env = placed_env(xy)
        target = env.decode(SchedulerExpert(env.action_space).act(env.state()))[0][0].tolist()
        assert hand_exchanges_delivered(xy, target), (xy, target)
        sizes.add(sum(t >= 0 for t in target))
        # Maximal: no exchange between two free robots could be added with every exchange passing
        # (a pair turned down earlier only meets more interference later).
        free = [i for i in range(n) if target[i] < 0 and i not in target]
        for i in free:
            for j in free:
                if xy[i][0] > xy[j][0]:
                    extra = list(target)
                    extra[i] = j
                    assert not hand_exchanges_delivered(xy, extra), (xy, target, i, j)
    assert len(sizes) >= 2  # cases with different numbers of exchanges


def test_scheduler_pairs_far_apart_exchange_together_and_the_east_robot_sends():
    env = placed_env([(0.0, 0.0), (150.0, 0.0), (3000.0, 0.0), (3100.0, 40.0)])
    target, power = env.decode(SchedulerExpert(env.action_space).act(env.state()))
    assert target.tolist() == [[-1, 0, -1, 2]]
    assert torch.all(power[target >= 0] == RADIO.power_mw(1.0))
    result = env.step(SchedulerExpert(env.action_space).act(env.state()))
    assert all(bool(phase.delivered.sum() == 2) for phase in env.last_phases)
    # At t = 1 the senders hold their partner's entry of t = 1 (age 0) and the receivers the sender's
    # of t = 0.5; each robot knows nothing of the far pair (age 1): (0 + 0 + 1 + 1 + 0 + 0.5 + 1 + 1) / 8.
    assert result.info["aoi"].item() == pytest.approx(0.5625)


def test_scheduler_takes_the_pair_that_learns_most():
    # 0 - 1 - 2, 200 m apart: one exchange at a time fits (0 and 2 are out of each other's range).
    env = placed_env(LINE)
    state = env.get_state()
    state["time"] = torch.tensor([10.0])
    state["buffer"][0, [0, 1, 2], [0, 1, 2], TIMESTAMP] = 10.0
    state["buffer"][0, 0, 1, TIMESTAMP] = 9.0  # 0 heard from 1 at t = 9: pair {0, 1} has less to learn
    state["buffer"][0, 1, 0, TIMESTAMP] = 9.0
    env.set_state(state)
    target, _ = env.decode(SchedulerExpert(env.action_space).act(env.state()))
    assert target.tolist() == [[-1, -1, 1]]  # {1, 2}: robot 2 is east and sends


def test_velocity_scheduler_takes_the_pair_whose_velocities_disagree_most():
    # The line of the test above, with the timestamps favouring {1, 2} (the AoI score's pick) and
    # the velocity tables favouring {0, 1}: 0 holds 1's velocity far from what 1 holds of itself.
    env = placed_env(LINE)
    state = env.get_state()
    state["time"] = torch.tensor([10.0])
    state["buffer"][0, [0, 1, 2], [0, 1, 2], TIMESTAMP] = 10.0
    state["buffer"][0, 0, 1, TIMESTAMP] = 9.0
    state["buffer"][0, 1, 0, TIMESTAMP] = 9.0
    state["vel"][0] = torch.tensor([[1.0, 0.0], [1.0, 3.0], [1.0, 0.5]])
    state["buffer"][0, [0, 1, 2], [0, 1, 2], VX : VX + 2] = state["vel"][0]
    state["buffer"][0, 0, 1, VX : VX + 2] = torch.tensor([1.0, -3.0])  # 0's copy of 1 is stale
    env.set_state(state)
    aoi_target, _ = env.decode(SchedulerExpert(env.action_space).act(env.state()))
    assert aoi_target.tolist() == [[-1, -1, 1]]
    velocity = SchedulerExpert(env.action_space, score="velocity")
    value = velocity.exchange_value(env.state())[0]
    own = env.state()["vel"][0].double()
    table = env.state()["buffer"][0, ..., VX : VX + 2].double().clone()
    table[[0, 1, 2], [0, 1, 2]] = own
    for i in range(3):
        for j in range(3):
            assert value[i, j].item() == pytest.approx(float((table[i] - table[j]).pow(2).sum().sqrt()))
    target, _ = env.decode(velocity.act(env.state()))
    assert target.tolist() == [[-1, 0, -1]]  # {0, 1}: robot 1 is east and sends


def test_velocity_scheduler_is_silent_when_every_velocity_table_agrees():
    env = placed_env(LINE)  # stationary robots: every velocity is 0
    slots = SchedulerExpert(env.action_space, score="velocity").act(env.state())
    assert torch.all(slots == 0)
    with pytest.raises(ValueError, match="score: unknown 'speed'; allowed: aoi, velocity"):
        SchedulerExpert(env.action_space, score="speed")


def test_registered_schedulers_rank_by_their_own_score():
    env = DataDistributionEnv(num_envs=2, n_agents=12, mobility="flocking", seed=4)
    env.reset(seed=4)
    for _ in range(5):
        env.step(EXPERTS.get("aoi_scheduler")(env.action_space, 0).act(env.state()))
    for name, score in (("aoi_scheduler", "aoi"), ("velocity_scheduler", "velocity")):
        registered = EXPERTS.get(name)(env.action_space, 0)
        assert registered.score == score
        assert torch.equal(registered.act(env.state()), SchedulerExpert(env.action_space, score=score).act(env.state()))


def test_scheduler_exchanges_are_disjoint_and_all_delivered_on_random_teams():
    env = DataDistributionEnv(num_envs=4, n_agents=20, seed=1)
    env.reset(seed=1)
    expert = SchedulerExpert(env.action_space)
    exchanges = 0
    for _ in range(12):
        slots = expert.act(env.state())
        target, _ = env.decode(slots)
        sending = target >= 0
        times_addressed = torch.zeros(4, 20).scatter_add_(1, target.clamp_min(0), sending.float())
        assert bool((times_addressed <= 1).all())  # nobody is addressed twice
        assert not bool(((times_addressed > 0) & sending).any())  # a receiver does not send
        env.step(slots)
        request, answer = env.last_phases
        assert torch.equal(request.delivered, sending)
        assert int(answer.delivered.sum()) == int(sending.sum())
        exchanges += int(sending.sum())
    assert exchanges >= 4 * 12  # at least one exchange per environment and step


def test_scheduler_beats_mst_on_age_of_information():
    aoi = {}
    for name in ("aoi_scheduler", "mst"):
        env = DataDistributionEnv(num_envs=2, n_agents=20, max_steps=100, seed=7)
        env.reset(seed=7)
        expert = EXPERTS.get(name)(env.action_space, 0)
        for _ in range(100):
            result = env.step(expert.act(env.state()))
        aoi[name] = float(result.info["metric/aoi"].mean())
    assert aoi["aoi_scheduler"] < 0.7 * aoi["mst"], aoi


@pytest.mark.parametrize(
    "options",
    [{}, {"protocol": "push"}, {"half_duplex": True}, {"eavesdropping": False}, {"power_levels": (0.5, 1.0)}],
    ids=["two_way", "push", "half_duplex", "no_eavesdropping", "power_levels"],
)
def test_best_response_replays_each_candidate_exactly_as_the_env_steps(options):
    n, levels = 9, len(options.get("power_levels", (1.0,)))
    env = DataDistributionEnv(num_envs=3, n_agents=n, seed=1, **options)
    env.reset(seed=1)
    actions = torch.Generator().manual_seed(2)
    for _ in range(6):
        env.step(torch.randint(0, n * levels, (3, n), generator=actions))
    team = torch.randint(0, n * levels, (3, n), generator=actions)
    expert = BestResponseExpert(env.action_space)
    totals, candidates = expert.stamps_after(env.state(), team)
    assert bool((candidates[..., 0] == -1).all()) and candidates.shape[2] > 2
    saved = env.get_state()
    stepped = torch.zeros_like(totals)
    for i in range(n):  # robot i on each candidate, the others on the team's slots, stepped by the env
        for m in range(candidates.shape[2]):
            env.set_state(saved)
            played = team.clone()
            played[:, i] = slot_of_target(candidates[:, :, m], levels, levels - 1)[:, i]
            env.step(played)
            stepped[:, i, m] = env.buffer[..., TIMESTAMP].double().sum(dim=(1, 2))
    env.set_state(saved)
    assert torch.equal(totals, stepped)
    best = candidates.gather(2, totals.argmax(dim=2, keepdim=True)).squeeze(2)
    assert torch.equal(expert.respond(env.state(), team), slot_of_target(best, levels, levels - 1))


def test_best_response_candidates_are_silence_and_the_teammates_in_range():
    pos = torch.tensor([[[0.0, 0.0], [200.0, 0.0], [400.0, 0.0], [0.0, 240.0]]])
    env = DataDistributionEnv(num_envs=1, n_agents=4, seed=0)
    env.set_state({**env.get_state(), "pos": pos, "buffer": empty_buffers(pos, torch.zeros_like(pos))})
    candidates = BestResponseExpert(env.action_space).candidates(env.state())[0]
    assert candidates.tolist() == [[-1, 1, 3], [-1, 0, 2], [-1, 1, -1], [-1, 0, -1]]


def test_best_response_on_a_pair_within_range():
    pos = torch.tensor([[[0.0, 0.0], [200.0, 0.0]]])
    caller = torch.tensor([[0, 1]])  # robot 1 addresses robot 0
    answers = {}
    for half_duplex in (False, True):
        env = DataDistributionEnv(num_envs=1, n_agents=2, seed=0, half_duplex=half_duplex)
        env.set_state({**env.get_state(), "pos": pos, "buffer": empty_buffers(pos, torch.zeros_like(pos))})
        expert = BestResponseExpert(env.action_space)
        assert expert.act(env.state()).tolist() == [[1, 1]]  # alone on the air, each robot should talk
        answers[half_duplex] = expert.respond(env.state(), caller)[0, 0].item()
    # Full duplex: robot 0 calling back as well gets robot 1's answer, half a step fresher than its
    # request. Half duplex: two robots that both send hear nothing, so robot 0 should listen.
    assert answers == {False: 1, True: 0}


def test_slots_round_trip():
    n, levels = 5, 3
    target = torch.tensor([[-1, 0, 4, 2, 4], [1, 2, 3, 4, 0]])
    for level in range(levels):
        slots = slot_of_target(target, levels, level)
        want = torch.where(target == torch.arange(n), -1, target)
        assert torch.equal(target_of_slot(slots, levels), want)
    assert torch.equal(target_of_slot(torch.zeros(1, n, dtype=torch.long), levels), torch.full((1, n), -1))


def test_minimum_spanning_tree_matches_scipy():
    gen = torch.Generator().manual_seed(0)
    for n in (2, 5, 13):
        pos = torch.rand(6, n, 2, generator=gen) * 1000
        tree = minimum_spanning_tree(pos)
        dist = torch.cdist(pos.double(), pos.double())
        for b in range(pos.shape[0]):
            assert torch.equal(tree[b], tree[b].T) and int(tree[b].sum()) == 2 * (n - 1)
            assert connected_components(tree[b].numpy(), directed=False)[0] == 1
            want = scipy_mst(dist[b].numpy()).sum()
            assert float(dist[b][tree[b]].sum()) / 2 == pytest.approx(want, rel=1e-9)
            parent = peel_parents(tree[b : b + 1])[0]
            assert int((parent < 0).sum()) == 1
            assert all(bool(tree[b, i, p]) for i, p in enumerate(parent.tolist()) if p >= 0)


# --- observation graph -----------------------------------------------------------------------
def test_buffer_graph():
    b, n, levels = 2, 3, 2
    env = DataDistributionEnv(num_envs=b, n_agents=n, seed=3, power_levels=(0.5, 1.0))
    obs = env.reset()
    for _ in range(2):
        obs = env.step(torch.randint(0, n * levels, (b, n), generator=torch.Generator().manual_seed(1))).obs
    graph = env.graph_builder(obs)
    per_env = n + n * n
    assert graph.x.shape == (b * per_env, 9) and graph.batch.shape == (b * per_env,)
    parents = obs["buffer"][..., PARENT]
    num_tree, num_cand = int((parents >= 0).sum()), b * n * n * levels
    assert num_tree > 0
    assert graph.edge_index.shape == (2, num_tree + num_cand) and graph.edge_attr.shape == (num_tree + num_cand, 2)
    assert int(graph.candidate.sum()) == num_cand and not bool(graph.candidate[:num_tree].any())

    def entry(env_: int, i: int, j: int) -> int:
        return env_ * per_env + n + i * n + j

    # Tree edges: parent entry -> child entry inside one robot's buffer.
    want = {
        (entry(e, i, int(parents[e, i, j])), entry(e, i, j))
        for e in range(b)
        for i in range(n)
        for j in range(n)
        if parents[e, i, j] >= 0
    }
    assert set(map(tuple, graph.edge_index[:, :num_tree].T.tolist())) == want
    # Candidate edges into robot i in edge order: slot k addresses entry (i + k // L) mod N at level k % L.
    for e in range(b):
        for i in range(n):
            into = graph.candidate & (graph.edge_index[1] == graph.agent_index[e, i])
            src = graph.edge_index[0, into].tolist()
            assert src == [entry(e, i, (i + k // levels) % n) for k in range(n * levels)]
            assert graph.edge_attr[into, 1].tolist() == [0.5, 1.0] * n
    # ... and the env's decoding of slot k is that same robot (slot 0, the own entry: silence).
    for k in range(n * levels):
        target, power = env.decode(torch.full((b, n), k))
        want = torch.where(torch.tensor(k // levels == 0), -1, (torch.arange(n) + k // levels) % n)
        assert torch.equal(target, want.expand(b, n))
        assert torch.all(power == RADIO.power_mw((0.5, 1.0)[k % levels]))
    # Own entries: is_own_entry 1, age 0 (stamped at the current time); robots carry t / 500.
    t = float(obs["time"][0])
    for e in range(b):
        for i in range(n):
            own = graph.x[entry(e, i, i)]
            assert own[:3].tolist() == [0.0, 1.0, 1.0] and float(own[3]) == 0.0 and own[4:8].abs().sum() == 0
            other = graph.x[entry(e, i, (i + 1) % n)]
            assert other[:3].tolist() == [0.0, 1.0, 0.0]
            age = (t - float(obs["buffer"][e, i, (i + 1) % n, TIMESTAMP])) / 500.0
            assert float(other[3]) == pytest.approx(age)
            robot = graph.x[graph.agent_index[e, i]]
            assert robot[:3].tolist() == [1.0, 0.0, 0.0] and float(robot[3]) == pytest.approx(t / 500.0)
    assert graph.node_type.view(b, per_env)[:, :n].eq(0).all() and graph.node_type.view(b, per_env)[:, n:].eq(1).all()


def test_candidate_range_blocks_the_teammates_a_buffer_places_far_away():
    """4 robots on a line at 0, 200, 400, 600 m; robot 0 has heard of robots 1 and 2 (its buffer
    places them at 200 and 450 m: 2's entry is old) and never of robot 3. With a 250 m range, robot
    0's slot for robot 2 is blocked at both power levels; silence, robot 1 and the unknown robot 3
    stay open. Blocked candidates get probability 0 in the edge-choice head."""
    from swarmgnn.envs.data_distribution.graph import BufferGraphBuilder
    from swarmgnn.models.heads import EdgeChoiceHead, head_config

    n, levels = 4, 2
    pos = torch.tensor([[[0.0, 0.0], [200.0, 0.0], [400.0, 0.0], [600.0, 0.0]]])
    buf = empty_buffers(pos, torch.zeros(1, n, 2))
    buf[0, 0, 1, X : X + 2] = torch.tensor([200.0, 0.0])
    buf[0, 0, 1, PARENT] = 0.0
    buf[0, 0, 2, X : X + 2] = torch.tensor([450.0, 0.0])
    buf[0, 0, 2, PARENT] = 1.0
    obs = {"buffer": buf, "pos": pos, "vel": torch.zeros(1, n, 2), "time": torch.tensor([5.0])}
    open_graph = BufferGraphBuilder((0.5, 1.0))(obs)
    assert open_graph.blocked is None
    graph = BufferGraphBuilder((0.5, 1.0), candidate_range=250.0)(obs)
    assert torch.equal(graph.edge_index, open_graph.edge_index)  # the same edges and slots
    assert not bool(graph.blocked[~graph.candidate].any())
    into = graph.candidate & (graph.edge_index[1] == graph.agent_index[0, 0])
    # Robot 0's slots: m = 0 (silence), 1 (robot 1), 2 (robot 2), 3 (robot 3), two levels each.
    assert graph.blocked[into].tolist() == [False, False, False, False, True, True, False, False]
    for i in range(1, n):  # the others know nobody: all open
        into_i = graph.candidate & (graph.edge_index[1] == graph.agent_index[0, i])
        assert not bool(graph.blocked[into_i].any())

    head = EdgeChoiceHead(EdgeChoiceActions(n * levels), 3, head_config({"hidden": [8]}), edge_dim=2)
    node_h = torch.randn(graph.num_nodes, 3)
    with torch.no_grad():
        probs = head(node_h[graph.agent_index.reshape(-1)].view(1, n, 3), graph, node_h).probs
    assert probs[0, 0, 4:6].tolist() == [0.0, 0.0]
    assert float(probs[0, 0].sum()) == pytest.approx(1.0) and bool((probs[0, 0, :4] > 0).all())
    assert bool((probs[0, 1:] > 0).all())
    # Every candidate of robot 0 blocked but silence: it stays silent.
    graph.blocked[into] = True
    graph.blocked[into.nonzero()[:levels].flatten()] = False
    with torch.no_grad():
        probs = head(node_h[graph.agent_index.reshape(-1)].view(1, n, 3), graph, node_h).probs
    assert float(probs[0, 0, :levels].sum()) == pytest.approx(1.0)


def test_candidate_range_is_a_task_option():
    env = make_task("data_distribution", n_agents=6, num_envs=2, candidate_range=300.0)
    assert env.graph_builder.candidate_range == 300.0
    assert env.graph_builder(env.reset()).blocked is not None
    with pytest.raises(ConfigError) as err:
        make_task("data_distribution", candidate_range=0.0)
    assert err.value.field == "task.options.candidate_range"


# --- env -------------------------------------------------------------------------------------
@pytest.mark.parametrize("connect_range", [250.0, 180.0])  # at 180 m most draws of 12 robots are redrawn
def test_reset_positions_in_the_square_and_connected(connect_range):
    env = DataDistributionEnv(num_envs=8, n_agents=12, seed=4, connect_range=connect_range)
    obs = env.reset()
    assert env.half_side == pytest.approx(500.0 * math.sqrt(12 / 40))
    assert bool((obs["pos"].abs() <= env.half_side).all())
    for b in range(8):
        adj = (torch.cdist(obs["pos"][b], obs["pos"][b]) <= connect_range).numpy()
        assert connected_components(adj, directed=False)[0] == 1
    assert torch.all(obs["vel"] == 0) and torch.all(obs["time"] == 0)
    assert torch.equal(obs["buffer"], empty_buffers(obs["pos"], obs["vel"]))


def test_state_round_trip_is_bit_for_bit():
    env = DataDistributionEnv(num_envs=2, n_agents=5, seed=7, mobility="random_walk", max_steps=50)
    env.reset()
    gen = torch.Generator().manual_seed(2)
    actions = [torch.randint(0, 5, (2, 5), generator=gen) for _ in range(9)]
    for a in actions[:3]:
        env.step(a)
    snapshot = env.get_state()

    def run() -> list[torch.Tensor]:
        out = []
        for a in actions[3:]:
            r = env.step(a)
            out += [r.obs["pos"], r.obs["vel"], r.obs["buffer"], r.reward, env._sums.clone()]
        return out

    first = run()
    env.set_state(snapshot)
    second = run()
    assert all(torch.equal(x, y) for x, y in zip(first, second, strict=True))
    assert not torch.equal(first[0], first[-5])  # the robots moved


@pytest.mark.parametrize("protocol", ["two_way", "push"])
def test_episode_return_is_minus_the_time_mean_aoi(protocol):
    env = DataDistributionEnv(num_envs=3, n_agents=6, seed=1, max_steps=10, protocol=protocol)
    env.reset()
    expert = MSTExpert(env.action_space, p=0.5, seed=2)
    total = torch.zeros(3)
    aois = []
    for t in range(10):
        r = env.step(expert.act(env.state()))
        total += r.reward[:, 0]
        aois.append(r.info["aoi"])
        assert torch.all(r.reward == r.reward[:, :1])  # team-shared
        assert bool(r.truncated.all()) is (t == 9) and not bool(r.terminated.any())
    info = r.info
    torch.testing.assert_close(info["episode_return"], -info["metric/aoi"])
    torch.testing.assert_close(info["episode_return"], total)
    torch.testing.assert_close(info["metric/aoi"], torch.stack(aois).mean(0))
    assert bool((info["metric/aoi"] > 0).all())
    assert bool(((info["metric/delivery_rate"] >= 0) & (info["metric/delivery_rate"] <= 1)).all())
    # Reset after the truncation: a fresh episode.
    assert torch.all(env.time == 0) and torch.all(r.obs["time"] == 0)
    assert torch.all(r.final_obs["time"] == 10 * env.dt)


@pytest.mark.parametrize(("reward", "mobility"), [("aoi", "stationary"), ("variance", "random_walk")])
def test_neighbourhood_credit_against_a_loop_over_robots(reward, mobility):
    n, r = 7, 300.0
    env = DataDistributionEnv(
        num_envs=2, n_agents=n, seed=3, max_steps=20, reward=reward, mobility=mobility, credit_range=r
    )
    env.reset()
    expert = MSTExpert(env.action_space, p=0.5, seed=4)
    for _ in range(6):
        out = env.step(expert.act(env.state()))
    pos, vel, buf, time = env.pos, env.vel, env.buffer, env.time
    scale = env.dt / env.duration
    for b in range(2):
        if reward == "aoi":
            own = [float(time[b] - buf[b, k, :, TIMESTAMP].mean()) for k in range(n)]
        else:
            mean_v = vel[b].mean(0)
            own = [float(((vel[b, k] - mean_v) ** 2).sum()) for k in range(n)]
        for i in range(n):
            near = [k for k in range(n) if float((pos[b, i] - pos[b, k]).norm()) <= r]
            assert i in near
            expected = -sum(own[k] for k in near) / len(near) * scale
            assert float(out.reward[b, i]) == pytest.approx(expected, rel=1e-5)
        # Each robot's own part averages to the team cost: range 0 keeps the team's mean reward.
        assert sum(own) / n == pytest.approx(-float(out.info["team_reward"][b]) / scale, rel=1e-5)


def test_credit_range_zero_and_unbounded():
    rewards = {}
    for r in (None, 0.0, 1e9):  # 40 robots: more than torch.cdist's exact path takes
        env = DataDistributionEnv(num_envs=3, n_agents=40, seed=5, max_steps=10, credit_range=r)
        env.reset()
        expert = MSTExpert(env.action_space, p=0.5, seed=6)
        for _ in range(5):
            out = env.step(expert.act(env.state()))
        rewards[r] = out
    team = rewards[None].reward
    torch.testing.assert_close(rewards[1e9].reward, team)  # every robot's neighbourhood is the team
    torch.testing.assert_close(rewards[0.0].reward.mean(1), team[:, 0])  # own parts average to the team
    assert not torch.allclose(rewards[0.0].reward, team)  # and differ between robots
    with pytest.raises(ConfigError) as err:
        make_task("data_distribution", credit_range=-1.0)
    assert err.value.field == "task.options.credit_range"


@pytest.mark.parametrize(
    "options", [{}, {"protocol": "push"}, {"mobility": "random_walk"}], ids=["two_way", "push", "mobile"]
)
def test_difference_reward_is_the_aoi_each_robots_action_removed(options):
    n = 9
    env = DataDistributionEnv(num_envs=3, n_agents=n, seed=3, max_steps=50, difference_reward=True, **options)
    env.reset(seed=3)
    actions = torch.Generator().manual_seed(4)
    for _ in range(5):
        env.step(torch.randint(0, n, (3, n), generator=actions))
    team = torch.randint(0, n, (3, n), generator=actions)
    saved = env.get_state()
    summed = {}
    for silent in [None, *range(n)]:  # the step taken, and the same step with robot i silent
        env.set_state(saved)
        played = team.clone()
        if silent is not None:
            played[:, silent] = 0
        result = env.step(played)
        summed[silent] = env.buffer[..., TIMESTAMP].double().sum(dim=(1, 2))
        if silent is None:
            reward = result.reward
    removed = torch.stack([summed[None] - summed[i] for i in range(n)], dim=1) / n**2  # [B, N]
    torch.testing.assert_close(reward.double(), removed * (env.dt / env.duration), rtol=1e-6, atol=1e-9)
    assert bool((reward[team == 0] == 0).all()) and bool((reward != 0).any())


def test_task_builds_and_refuses_bad_config():
    env = make_task("data_distribution", num_envs=2, n_agents=4, max_steps=5, power=0.64, protocol="push")
    assert isinstance(env, DataDistributionEnv) and env.n_agents == 4 and env.dt == 0.5
    assert env.radio.power_mw(0.64) == pytest.approx(0.64 * hand_full_power_mw())
    with pytest.raises(ConfigError, match=r"task\.n_agents: needs at least 2 robots") as err:
        make_task("data_distribution", n_agents=1)
    assert err.value.field == "task.n_agents"
    raw = {"name": "data_distribution", "options": {"reward": "variance", "mobility": "stationary"}}
    with pytest.raises(ConfigError, match=r"task\.options\.reward: variance needs moving robots") as err:
        task_spec(raw)
    assert err.value.field == "task.options.reward"
    raw["options"]["mobility"] = "flocking"
    assert task_spec(raw).options.mobility == "flocking"
    with pytest.raises(ConfigError) as err:
        make_task("data_distribution", protocol="shout")
    assert err.value.field == "task.options.protocol"
    for clash in ({"credit_range": 300.0}, {"reward": "variance", "mobility": "flocking"}):
        with pytest.raises(ConfigError, match="needs reward: aoi and no credit_range") as err:
            make_task("data_distribution", difference_reward=True, **clash)
        assert err.value.field == "task.options.difference_reward"


def velocity_variance(env: DataDistributionEnv) -> torch.Tensor:
    return env.vel.var(dim=1, unbiased=False).sum(-1)


def test_flocking_aligns_velocities_when_robots_communicate():
    # Two robots exchanging every step (MST, p = 1) agree on one velocity.
    pair = DataDistributionEnv(num_envs=4, n_agents=2, seed=0, mobility="flocking")
    pair.reset()
    start = velocity_variance(pair)
    expert = MSTExpert(pair.action_space, p=1.0)
    for _ in range(30):
        pair.step(expert.act(pair.state()))
    assert bool((velocity_variance(pair) < 0.01 * start).all())

    team = DataDistributionEnv(num_envs=4, n_agents=8, seed=0, mobility="flocking")
    idle = DataDistributionEnv(num_envs=4, n_agents=8, seed=0, mobility="flocking")
    team.reset(), idle.reset()
    start = velocity_variance(team)
    expert = MSTExpert(team.action_space, p=1.0)
    for _ in range(30):
        team.step(expert.act(team.state()))
        idle.step(torch.zeros(4, 8, dtype=torch.long))
        assert bool((team.vel.abs() <= team.max_speed).all())
    assert float(velocity_variance(team).sum()) < 0.7 * float(start.sum())
    # Without messages every buffer holds only the own velocity: no alignment, no change.
    torch.testing.assert_close(velocity_variance(idle), start)
    # Flocking robots are not held in the square; the own entries follow the motion.
    eye = torch.arange(8)
    assert torch.equal(team.buffer[:, eye, eye, X : X + 2], team.pos)
    assert torch.equal(team.buffer[:, eye, eye, VX : VX + 2], team.vel)


@pytest.mark.parametrize("mobility", ["random_walk", "flocking"])
def test_max_speed_is_respected(mobility):
    env = DataDistributionEnv(num_envs=4, n_agents=6, seed=2, mobility=mobility, max_speed=0.5)
    env.reset()
    assert bool((env.vel.abs() <= 0.5).all()) and bool((env.vel != 0).any())
    expert = MSTExpert(env.action_space, p=1.0)
    moved = torch.zeros(())
    for _ in range(25):
        before = env.pos.clone()
        env.step(expert.act(env.state()))
        assert bool((env.vel.abs() <= 0.5).all())
        step = (env.pos - before).abs()
        assert bool((step <= 0.5 * 0.1 + 1e-5).all())  # 0.1 s of motion at most max_speed per axis
        moved = moved + step.sum()
        if mobility == "random_walk":
            assert bool((env.pos.abs() <= env.half_side).all())
    assert float(moved) > 0


def test_flocking_on_true_neighbours_averages_the_velocities_within_range() -> None:
    """flocking_source=neighbours: each robot's acceleration is the mean of (v_j - v_i) over the robots
    within connect_range (itself included), whatever its buffer holds; out of range it keeps its velocity."""
    env = DataDistributionEnv(1, 3, mobility="flocking", max_speed=5.0, flocking_source="neighbours")
    env.reset(seed=0)
    env.pos = torch.tensor([[[0.0, 0.0], [100.0, 0.0], [900.0, 0.0]]])
    env.vel = torch.tensor([[[1.0, 0.0], [-1.0, 2.0], [0.5, 0.5]]])
    before = env.vel.clone()
    start_pos = env.pos.clone()
    env.step(torch.zeros(1, 3, dtype=torch.long))  # everyone silent: the buffers know nothing new
    pair_mean = (before[0, 0] + before[0, 1]) / 2
    expected = torch.stack(
        [
            before[0, 0] + 0.1 * (pair_mean - before[0, 0]),
            before[0, 1] + 0.1 * (pair_mean - before[0, 1]),
            before[0, 2],
        ]
    )
    assert torch.allclose(env.vel[0], expected, atol=1e-6)
    buffered = DataDistributionEnv(1, 3, mobility="flocking", max_speed=5.0)
    buffered.reset(seed=0)
    buffered.pos, buffered.vel = start_pos, before.clone()
    buffered.buffer[:, [0, 1, 2], [0, 1, 2], 4:6] = before
    buffered.step(torch.zeros(1, 3, dtype=torch.long))
    assert torch.allclose(buffered.vel, before)  # a buffer that knows only itself gives no acceleration
