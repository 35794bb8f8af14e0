"""task_allocation: reward terms by hand, completion (once, first robot, same-step tie), placement,
termination, duplicate approaches, VMAS / TorchRL interop, and the nearest-task expert."""

from __future__ import annotations

import math

import pytest
import torch
import vmas

from swarmgnn.core.errors import ConfigError
from swarmgnn.core.spaces import ContinuousActions, DiscreteActions
from swarmgnn.envs import make_task
from swarmgnn.envs.vmas.allocation import TaskAllocation, box_gap, completions, duplicate_pairs, place_apart
from swarmgnn.experiment.evaluate import run_episodes
from swarmgnn.experts import EXPERTS, NearestTaskExpert

METRICS = {
    "tasks_completed",
    "all_done",
    "completion_steps",
    "duplicate_approaches",
    "obstacle_collisions",
    "robot_collisions",
}


def _env(n_agents: int = 2, num_envs: int = 1, **options):
    options = {"num_tasks": 2, "num_obstacles": 1, "shared_reward": False, "continuous_actions": False, **options}
    return make_task("task_allocation", num_envs=num_envs, n_agents=n_agents, seed=0, max_steps=50, **options)


def _set(scenario, robots=None, tasks=None, boxes=None, env: int = 0) -> None:
    """Place env `env`'s entities (lists of (x, y)); robots stand still and start their step there."""
    for entities, points in ((scenario.world.agents, robots), (scenario.task_landmarks, tasks)):
        for entity, p in zip(entities, points or [], strict=False):
            entity.set_pos(torch.tensor(p, dtype=torch.float32), batch_index=env)
            entity.set_vel(torch.zeros(2), batch_index=env)
    for entity, p in zip(scenario.box_landmarks, boxes or [], strict=False):
        entity.set_pos(torch.tensor(p, dtype=torch.float32), batch_index=env)
    scenario.prev_pos = scenario.positions().clone()


def _move(scenario, robots, env: int = 0) -> None:
    for agent, p in zip(scenario.world.agents, robots, strict=True):
        agent.set_pos(torch.tensor(p, dtype=torch.float32), batch_index=env)


# --- reward terms -----------------------------------------------------------------------------


def test_distance_term_is_the_gain_toward_the_nearest_open_task():
    env = _env()
    s = env.scenario
    _set(s, robots=[(0.0, 0.0), (-0.5, 0.5)], tasks=[(0.5, 0.0), (-0.8, 0.8)], boxes=[(0.8, -0.8)])
    _move(s, [(0.1, 0.0), (-0.5, 0.4)])  # robot 0: 0.1 closer to task 0; robot 1: further from task 1
    reward, completed, _ = s.team_reward()
    d_prev = math.hypot(0.3, 0.3)  # robot 1 to task 1, its nearest
    d_now = math.hypot(0.3, 0.4)
    assert reward[0].tolist() == pytest.approx([10 * 0.1, 10 * (d_prev - d_now)], abs=1e-5)
    assert not completed.any()
    # A closed task no longer counts: with task 0 closed, robot 0's nearest is task 1.
    s.task_open[0, 0] = False
    reward, _, _ = s.team_reward()
    gain = math.hypot(0.8, 0.8) - math.hypot(0.9, 0.8)
    assert reward[0, 0].item() == pytest.approx(10 * gain, abs=1e-5)


def test_completion_bonus_goes_to_the_completing_robot():
    env = _env()
    s = env.scenario
    _set(s, robots=[(0.4, 0.0), (-0.5, -0.5)], tasks=[(0.5, 0.0), (-0.8, 0.8)], boxes=[(0.8, -0.8)])
    _move(s, [(0.47, 0.0), (-0.5, -0.5)])  # within task_radius 0.05 of task 0
    reward, completed, _ = s.team_reward()
    assert completed[0].tolist() == [True, False]
    assert reward[0].tolist() == pytest.approx([20.0 + 10 * 0.07, 0.0], abs=1e-5)


def test_contact_penalty_for_boxes_and_optionally_robots():
    env = _env()
    s = env.scenario
    # Box 0.2 x 0.2 at the origin; robot 0's surface on its right face (gap 0); robot 1 far away.
    _set(s, robots=[(0.15, 0.0), (-0.6, -0.6)], tasks=[(0.8, 0.8), (-0.8, 0.8)], boxes=[(0.0, 0.0)])
    reward, _, _ = s.team_reward()
    assert reward[0].tolist() == pytest.approx([-1.0, 0.0], abs=1e-5)
    robots = make_task(
        "task_allocation", num_envs=1, n_agents=2, seed=0, num_tasks=2, num_obstacles=1, penalize_robot_contacts=True
    )
    s = robots.scenario
    _set(s, robots=[(0.5, 0.0), (0.6, 0.0)], tasks=[(0.8, 0.8), (-0.8, 0.8)], boxes=[(-0.6, -0.6)])  # robots touch
    reward, _, _ = s.team_reward()
    assert reward[0].tolist() == pytest.approx([-1.0, -1.0], abs=1e-5)


def test_box_gap_is_the_distance_to_the_box_surface():
    centres = torch.tensor([[[0.0, 0.0]]])
    half = torch.tensor([0.1, 0.2])
    pos = torch.tensor([[[0.3, 0.0], [0.0, -0.5], [0.4, 0.6], [0.05, 0.0]]])
    gap = box_gap(pos, centres, half, radius=0.05)[0, :, 0]
    assert gap.tolist() == pytest.approx([0.15, 0.25, math.hypot(0.3, 0.4) - 0.05, -0.05], abs=1e-6)


def test_shared_reward_gives_every_robot_the_team_sum():
    own, shared = _env(n_agents=3, num_envs=4), _env(n_agents=3, num_envs=4, shared_reward=True)
    own.reset(seed=2)
    shared.reset(seed=2)
    actions = torch.randint(0, 9, (4, 3), generator=torch.Generator().manual_seed(0))
    a, b = own.step(actions), shared.step(actions)
    assert torch.allclose(b.reward, a.reward.sum(dim=-1, keepdim=True).expand(4, 3), atol=1e-5)
    assert torch.allclose(a.info["team_reward"], b.info["team_reward"], atol=1e-5)


# --- completion -----------------------------------------------------------------------------------


def test_a_task_pays_once_to_the_first_robot():
    env = _env()
    s = env.scenario
    _set(s, robots=[(0.5, 0.0), (0.5, 0.3)], tasks=[(0.5, 0.03), (-0.8, 0.8)], boxes=[(0.8, -0.8)])
    s.post_step()  # robot 0 is within 0.05 of task 0: it completes it
    assert s.task_open[0].tolist() == [False, True]
    assert s.reward(s.world.agents[0])[0].item() == pytest.approx(20.0, abs=1e-5)
    assert s.current_metrics()["tasks_completed"].item() == 1.0
    # Robot 1 arrives later: the task is gone, no bonus (its distance term is toward task 1 now).
    _move(s, [(0.5, 0.0), (0.5, 0.03)])
    s.post_step()
    assert s.task_open[0].tolist() == [False, True]
    gain = math.hypot(1.3, 0.5) - math.hypot(1.3, 0.77)
    assert s.reward(s.world.agents[1])[0].item() == pytest.approx(10 * gain, abs=1e-5)
    assert s.current_metrics()["tasks_completed"].item() == 1.0


def test_same_step_tie_goes_to_the_lower_robot_index():
    env = _env()
    s = env.scenario
    # Both within task 0's radius at the same step; robot 1 is even closer: robot 0 still completes it.
    _set(s, robots=[(0.54, 0.0), (0.5, 0.01)], tasks=[(0.5, 0.0), (-0.8, 0.8)], boxes=[(0.8, -0.8)])
    s.post_step()
    rewards = [s.reward(a)[0].item() for a in s.world.agents]
    assert rewards == pytest.approx([20.0, 0.0], abs=1e-5)
    assert s.task_open[0].tolist() == [False, True]


def test_completions_batched():
    distance = torch.tensor(
        [
            [[0.01, 1.0, 0.2], [0.02, 0.04, 0.2]],  # env 0: task 0 tie (robot 0), task 1 robot 1, task 2 nobody
            [[0.01, 1.0, 1.0], [1.0, 1.0, 0.03]],  # env 1: task 0 closed already; task 2 robot 1
        ]
    )
    task_open = torch.tensor([[True, True, True], [False, True, True]])
    completed, per_robot = completions(distance, task_open, task_radius=0.05)
    assert completed.tolist() == [[True, True, False], [False, False, True]]
    assert per_robot.tolist() == [[1.0, 1.0], [0.0, 1.0]]


# --- placement --------------------------------------------------------------------------------------


def _check_apart(s, gap: float) -> None:
    """Every pair of entities of every env is clear by the spawn rules, and everything is inside."""
    pos, tasks, boxes = s.positions(), s.task_positions(), s.box_positions()
    r, tr = s.agent_radius, max(s.task_radius, s.agent_radius)
    eye = torch.eye(pos.shape[1], dtype=torch.bool)
    robot_pairs = torch.cdist(pos, pos).masked_fill(eye, math.inf)
    assert bool((robot_pairs >= 2 * r + gap - 1e-5).all())
    task_eye = torch.eye(tasks.shape[1], dtype=torch.bool)
    assert bool((torch.cdist(tasks, tasks).masked_fill(task_eye, math.inf) >= 2 * tr + gap - 1e-5).all())
    assert bool((torch.cdist(pos, tasks) >= r + tr + gap - 1e-5).all())  # no task done at the start
    assert bool((box_gap(pos, boxes, s.box_half, r) > 0).all())
    assert bool((box_gap(tasks, boxes, s.box_half, tr) > 0).all())  # a robot on a task clears every box
    # Boxes do not overlap: their axis-aligned extents are apart along some axis.
    apart = ((boxes.unsqueeze(2) - boxes.unsqueeze(1)).abs() > 2 * s.box_half).any(dim=-1)
    box_eye = torch.eye(boxes.shape[1], dtype=torch.bool)
    assert bool((apart | box_eye).all())
    assert bool((boxes.abs() + s.box_half <= s.arena_size).all())
    assert bool((pos.abs() <= s.arena_size - r).all()) and bool((tasks.abs() <= s.arena_size).all())


def test_placement_keeps_everything_apart_over_many_seeded_resets():
    env = make_task("task_allocation", num_envs=64, n_agents=3, seed=0)
    s = env.scenario
    for seed in range(8):
        env.reset(seed=seed)
        _check_apart(s, s.spawn_gap)
        assert bool(s.task_open.all())
    # A single environment's reset (inside the adapter's auto-reset) follows the same rules.
    for index in range(4):
        env.env.reset_at(index)
    _check_apart(s, s.spawn_gap)


def test_placement_is_seeded():
    a, b = make_task("task_allocation", num_envs=8, seed=0), make_task("task_allocation", num_envs=8, seed=0)
    a.reset(seed=3)
    b.reset(seed=3)
    assert torch.equal(a.scenario.box_positions(), b.scenario.box_positions())
    assert torch.equal(a.scenario.task_positions(), b.scenario.task_positions())
    a.reset(seed=4)
    assert not torch.equal(a.scenario.task_positions(), b.scenario.task_positions())


def test_placement_refuses_a_crowded_arena():
    with pytest.raises(ConfigError, match="could not place"):
        place_apart(torch.full((50,), 0.2), batch=4, half=0.5, gap=0.0)
    with pytest.raises(ConfigError, match="arena_size"):
        make_task("task_allocation", num_envs=1, arena_size=0.1)


# --- termination, metrics ---------------------------------------------------------------------------


def test_episode_terminates_when_every_task_is_done():
    env = _env(num_envs=2)
    env.reset(seed=0)
    s = env.scenario
    s.task_open[0, 1:] = False  # env 0: only task 0 is left
    task = s.task_positions()[0, 0].tolist()
    far = (-0.9 if task[0] > 0 else 0.9, -0.9 if task[1] > 0 else 0.9)  # the opposite corner
    _set(s, robots=[task, far], env=0)
    result = env.step(torch.zeros(2, 2, dtype=torch.long))
    assert result.terminated.tolist() == [True, False] and not result.truncated.any()
    assert result.info["metric/tasks_completed"][0].item() == 2.0
    assert result.info["metric/all_done"][0].item() == 1.0
    assert result.info["metric/completion_steps"][0].item() == 1.0
    assert result.reward[0, 0].item() == pytest.approx(20.0, abs=1e-4)
    # Env 0 was reset for its next episode; env 1 goes on.
    assert s.task_open[0].all() and s.step_count.tolist() == [0, 1]
    assert result.final_obs["landmark_x"][0, :2, 2].tolist() == [0.0, 0.0]  # closed tasks: active 0


def test_closed_tasks_are_flagged_inactive_in_the_landmark_nodes():
    env = _env(num_envs=1)
    obs = env.reset(seed=0)
    assert obs["landmark_x"].shape == (1, 3, 5) and obs["landmark_pos"].shape == (1, 3, 2)
    expected = [[1.0, 0.0, 1.0, 0.1, 0.1], [1.0, 0.0, 1.0, 0.1, 0.1], [0.0, 1.0, 1.0, 0.2, 0.2]]
    assert torch.allclose(obs["landmark_x"][0], torch.tensor(expected))
    env.scenario.task_open[0, 1] = False
    x, pos = env.scenario.landmark_features()
    assert x[0, :, 2].tolist() == [1.0, 0.0, 1.0]
    assert torch.equal(pos[0, 1], env.scenario.task_positions()[0, 1])  # it keeps its place
    graph = env.graph_builder(obs)
    assert graph.x.shape == (2 + 3, env.graph_builder.node_dim)


def test_duplicate_approaches_by_hand():
    # 3 robots, 2 tasks at (1, 0) and (-1, 0); every robot's nearest is task 0.
    tasks = torch.tensor([[1.0, 0.0], [-1.0, 0.0]])
    prev = torch.tensor([[0.5, 0.0], [0.5, 0.2], [0.6, -0.2]])
    now = torch.tensor([[0.6, 0.0], [0.6, 0.2], [0.55, -0.2]])  # robots 0, 1 get closer, robot 2 backs off
    task_open = torch.tensor([[True, True]])
    d_prev, d_now = torch.cdist(prev, tasks)[None], torch.cdist(now, tasks)[None]
    assert duplicate_pairs(d_prev, d_now, task_open).tolist() == [1.0]
    now[2] = torch.tensor([0.65, -0.2])  # all three closing on task 0: 3 pairs
    assert duplicate_pairs(d_prev, torch.cdist(now, tasks)[None], task_open).tolist() == [3.0]
    assert duplicate_pairs(d_prev, torch.cdist(now, tasks)[None], torch.tensor([[False, True]])).tolist() == [0.0]
    assert duplicate_pairs(d_prev, torch.cdist(now, tasks)[None], torch.tensor([[False, False]])).tolist() == [0.0]
    # Through the scenario: the step's count is the duplicate_approaches metric.
    env = _env(n_agents=3)
    s = env.scenario
    _set(s, robots=prev.tolist(), tasks=tasks.tolist(), boxes=[(0.0, 0.8)])
    _move(s, [(0.6, 0.0), (0.6, 0.2), (0.55, -0.2)])
    s.post_step()
    assert s.current_metrics()["duplicate_approaches"].item() == 1.0


@pytest.mark.parametrize("continuous", [True, False])
def test_metrics_agree_between_vmas_infos_and_the_adapter(continuous):
    steps, seed = 8, 3
    team = make_task(
        "task_allocation", num_envs=4, n_agents=3, max_steps=steps, seed=seed, continuous_actions=continuous
    )
    env = vmas.make_env(
        scenario=TaskAllocation(), num_envs=4, n_agents=3, continuous_actions=continuous, seed=seed, max_steps=steps
    )
    assert torch.equal(env.scenario.positions(), team.scenario.positions())
    assert team.action_space == (ContinuousActions(2, -1.0, 1.0) if continuous else DiscreteActions(9))
    generator = torch.Generator().manual_seed(4)
    sums: dict[str, torch.Tensor] = {}
    for _ in range(steps):
        actions = team.action_space.sample((4, 3), generator=generator)
        per_agent = actions if continuous else actions.unsqueeze(-1)
        _, rewards, _, infos = env.step(list(per_agent.unbind(dim=1)))
        result = team.step(actions)
        assert torch.equal(torch.stack(rewards, dim=1), result.reward)
        assert set(infos[0]) == METRICS
        for name, value in infos[0].items():
            sums[name] = sums.get(name, 0) + value
    for name, (_, mode) in env.scenario.step_metrics().items():
        expected = sums[name] if mode == "sum" else infos[0][name]
        assert torch.allclose(result.info[f"metric/{name}"], expected), name


# --- interop ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("continuous", [True, False])
def test_vmas_make_env_runs_and_reward_asked_again_is_the_same(continuous):
    env = vmas.make_env(
        scenario=TaskAllocation(), num_envs=4, n_agents=3, continuous_actions=continuous, seed=0, max_steps=10
    )
    obs = env.reset()
    assert len(obs) == 3 and obs[0].shape == (4, 4)
    generator = torch.Generator().manual_seed(0)
    for _ in range(4):
        if continuous:
            actions = [torch.rand(4, 2, generator=generator) * 2 - 1 for _ in range(3)]
        else:
            actions = [torch.randint(0, 9, (4, 1), generator=generator) for _ in range(3)]
        obs, rewards, dones, infos = env.step(actions)
        for agent, reward in zip(env.agents, rewards, strict=True):
            assert torch.equal(env.scenario.reward(agent), reward) and torch.equal(env.scenario.reward(agent), reward)
    assert rewards[0].shape == (4,) and dones.dtype == torch.bool
    assert all(value.shape == (4,) and value.dtype == torch.float32 for value in infos[0].values())
    if continuous:
        assert env.action_space[0].shape == (2,)
    else:
        assert env.action_space[0].n == 9


def test_vmas_observation_with_entities():
    env = vmas.make_env(scenario=TaskAllocation(), num_envs=2, n_agents=3, seed=0, observe_entities=True, num_tasks=4)
    obs = env.reset()
    assert obs[0].shape == (2, 4 + 3 * 4 + 2 * 10)
    s = env.scenario
    s.task_open[0, 1] = False
    row = s.observation(s.world.agents[0])
    rel = row[:, 4:16].view(2, 4, 3)
    assert rel[0, 1].tolist() == [0.0, 0.0, 0.0] and rel[1, 1, 2].item() == 1.0
    expected = s.task_positions()[1, 0] - s.world.agents[0].state.pos[1]
    assert torch.allclose(rel[1, 0, :2], expected)


@pytest.mark.parametrize("observe_entities", [False, True])
def test_torchrl_vmas_env_passes_check_env_specs(observe_entities):
    from torchrl.envs.libs.vmas import VmasEnv
    from torchrl.envs.utils import check_env_specs

    env = VmasEnv(
        scenario=TaskAllocation(),
        num_envs=4,
        n_agents=3,
        continuous_actions=True,
        max_steps=10,
        seed=0,
        observe_entities=observe_entities,
    )
    check_env_specs(env)
    rollout = env.rollout(5)
    assert rollout.batch_size == torch.Size([4, 5])
    for name in METRICS:
        assert rollout["next", "agents", "info", name].shape == (4, 5, 3, 1)


# --- experts ----------------------------------------------------------------------------------------------


def _mean_completed(name: str, env) -> float:
    expert = EXPERTS.get(name)(env.action_space, 0)
    values = run_episodes(env, lambda obs, env=env: expert.act(env.state()), seed=5)
    return sum(values["metric/tasks_completed"]) / len(values["metric/tasks_completed"])


def test_nearest_task_completes_more_tasks_than_random():
    def env():
        return make_task("task_allocation", num_envs=8, n_agents=3, max_steps=60, seed=5, num_tasks=6)

    greedy, random, idle = (_mean_completed(name, env()) for name in ("nearest_task", "random", "idle"))
    assert idle == 0.0
    assert greedy >= 3.0 and greedy > 2 * random + 1


def test_nearest_task_heads_for_the_nearest_open_task_and_brakes_when_none_is_left():
    expert = NearestTaskExpert(DiscreteActions(9))
    state = {
        "pos": torch.tensor([[[0.0, 0.0], [0.0, 0.0]], [[0.0, 0.0], [0.0, 0.0]]]),
        "vel": torch.tensor([[[0.0, 0.0], [0.0, 0.0]], [[0.0, 0.0], [0.3, 0.0]]]),
        "tasks": torch.tensor([[[0.5, 0.0], [0.0, -0.4]], [[0.5, 0.0], [0.0, -0.4]]]),
        "task_open": torch.tensor([[False, True], [False, False]]),
    }
    actions = expert.act(state)
    # Env 0: task 0 is closed, both head for task 1 straight down (-y): code 0 on x, 1 on y -> 1.
    # Env 1: none open: robot 0 holds still (0), robot 1 brakes against its +x velocity (-x: code 1 -> 3).
    assert actions.tolist() == [[1, 1], [0, 3]]


def test_nearest_task_pushes_proportionally_with_continuous_actions():
    expert = NearestTaskExpert(ContinuousActions(2, -1.0, 1.0))
    state = {
        "pos": torch.tensor([[[0.0, 0.0], [0.0, 0.0]]]),
        "vel": torch.tensor([[[0.0, 0.0], [0.0, 0.6]]]),
        "tasks": torch.tensor([[[0.5, 0.0], [0.0, 0.04]]]),
        "task_open": torch.tensor([[True, True]]),
    }
    forces = expert.act(state)
    # Robot 0: task 0.04 above, still: 10 x 0.04 up. Robot 1: the same task, but 0.6 upward speed
    # puts it 0.02 past the task within the 0.1 s lookahead: 10 x -0.02 (braking).
    assert forces.shape == (1, 2, 2)
    assert forces[0].flatten().tolist() == pytest.approx([0.0, 0.4, 0.0, -0.2], abs=1e-6)


# --- image observations ------------------------------------------------------------------------


def test_image_crop_is_centred_on_its_robot_and_shows_a_task_at_its_offset():
    env = _env(n_agents=2, image_obs=True, image_size=64, image_fov=1.0)
    env.reset(seed=0)
    s = env.scenario
    _set(s, robots=[(0.0, 0.0), (-0.8, -0.5)], tasks=[(0.25, 0.125), (0.8, 0.8)], boxes=[(-0.6, 0.6)])
    image = s.extra_observations()["agent_image"]
    assert image.shape == (1, 2, 3, 64, 64) and image.dtype == torch.uint8
    green, blue, white, grey = [38, 178, 38], [38, 76, 217], [255, 255, 255], [128, 128, 128]
    # Pixel (i, j) of robot 0's crop has its centre at x = -0.5 + (j + 0.5) / 64, y = 0.5 - (i + 0.5) / 64:
    # the robot (radius 0.05, 3.2 px) covers the four centre pixels, task 0 at (0.25, 0.125) those
    # around row 24, column 48, and the floor between them is white.
    for i, j in ((31, 31), (31, 32), (32, 31), (32, 32)):
        assert image[0, 0, :, i, j].tolist() == blue
    for i, j in ((23, 47), (23, 48), (24, 47), (24, 48)):
        assert image[0, 0, :, i, j].tolist() == green
    assert image[0, 0, :, 28, 40].tolist() == white
    # Robot 1's crop starts at x = -1.3: its columns 0..18 (x < -1) lie beyond the arena's edge.
    assert image[0, 1, :, 20, 18].tolist() == grey and image[0, 1, :, 20, 19].tolist() == white
    # A closed task vanishes from the images.
    s.task_open[0, 0] = False
    assert s.extra_observations()["agent_image"][0, 0, :, 24, 48].tolist() == white
    # Every observation carries the crops, and the graph hands them to the models.
    obs = env.step(torch.zeros(1, 2, dtype=torch.long)).obs
    graph = env.graph_builder(obs)
    assert graph.agent_image is not None and torch.equal(graph.agent_image, obs["agent_image"])


def test_no_images_unless_asked():
    env = _env()
    obs = env.reset(seed=0)
    assert "agent_image" not in obs and env.graph_builder(obs).agent_image is None


def test_default_step_limit_separates_greedy_from_the_assignment_expert():
    # The registered step limit: greedy nearest-task completes at most 80% of the tasks on average,
    # the assignment expert clearly more (64 environments, one episode each).
    def env():
        return make_task("task_allocation", num_envs=64, seed=0)

    assert env().max_steps == 50
    greedy, assignment = (_mean_completed(name, env()) for name in ("nearest_task", "assignment"))
    assert greedy <= 8.0 and assignment >= greedy + 0.5


def test_closed_tasks_send_no_edges_in_the_graph():
    env = _env(n_agents=2, num_envs=2)
    obs = env.reset(seed=0)
    s = env.scenario
    t, o = s.num_tasks, s.num_obstacles
    nodes = 2 + t + o  # per environment: robots, then tasks, then boxes
    full = env.graph_builder(obs)
    assert full.num_edges == 2 * (2 * 1 + (t + o) * 2)  # robot pairs and every landmark -> robot
    s.task_open[1, 0] = False  # env 1 closes task 0
    obs = env.step(torch.zeros(2, 2, dtype=torch.long)).obs
    assert obs["landmark_visible"].tolist() == [[True] * (t + o), [False] + [True] * (t + o - 1)]
    graph = env.graph_builder(obs)
    closed = nodes + 2  # env 1's first task node
    assert graph.num_edges == full.num_edges - 2 and not bool((graph.edge_index[0] == closed).any())
    assert graph.num_nodes == full.num_nodes  # the node stays (features: active 0)
    assert graph.x[closed, 4 + 2].item() == 0.0
