"""Data-distribution episodes rendered through `swarmgnn render`: the robots in their square, the
links of each step (deliveries, overheard receptions, answers, failed attempts) and the AoI curve."""

from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest
import torch
import yaml

from swarmgnn.cli import main
from swarmgnn.envs.registry import make_task
from swarmgnn.experiment.build import build_expert
from swarmgnn.experiment.evaluate import expert_policy
from swarmgnn.experiment.render import (
    FAILED_COLOUR,
    OVERHEARD_COLOURS,
    PHASE_COLOURS,
    PhaseLinks,
    Scene,
    draw,
    encode,
    episode_frames,
    episode_scenes,
    transmissions,
)

N, ENVS, STEPS, SEED = 8, 2, 5, 0


def _rgb(colour: str) -> tuple[int, int, int]:
    """A hex colour `#rrggbb` as 0-255 channels."""
    return tuple(int(colour[i : i + 2], 16) for i in (1, 3, 5))


def _pixels_near(frame: np.ndarray, colour: str, tolerance: int = 24) -> int:
    """How many pixels of `frame` `[H, W, 3]` are within `tolerance` of `colour` in every channel."""
    return int((np.abs(frame.astype(int) - np.array(_rgb(colour))).max(axis=-1) <= tolerance).sum())


def _env():
    return make_task("data_distribution", num_envs=ENVS, n_agents=N, seed=SEED, max_steps=STEPS)


def _expected_counts() -> list[list[tuple[int, int, int]]]:
    """Per step and phase (delivered, overheard, failed) of environment 0, counted on a twin env
    stepped by hand from the env's own delivery flags and the two-way protocol (every addressed
    receiver of the request phase answers)."""
    env = _env()
    expert = build_expert("mst", env, seed=SEED)
    env.reset(seed=SEED)
    counts = []
    for _ in range(STEPS):
        env.step(expert.act(env.state()))
        request, answer = env.last_phases
        sent = int((env.last_target[0] >= 0).sum())
        answers_sent = int(request.direct[0].sum())
        step = []
        for phase, tried in ((request, sent), (answer, answers_sent)):
            delivered = int(phase.delivered[0].sum())
            overheard = int(((phase.sender[0] >= 0) & ~phase.direct[0]).sum())
            step.append((delivered, overheard, tried - delivered))
        counts.append(step)
    return counts


def test_scenes_hold_the_links_of_every_step_of_environment_0():
    env = _env()
    scenes = episode_scenes(env, expert_policy("mst", SEED), SEED)
    assert len(scenes) == STEPS
    expected = _expected_counts()
    got = [[(len(p.delivered), len(p.overheard), len(p.failed)) for p in scene.links] for scene in scenes]
    assert got == expected
    assert sum(p.count() for scene in scenes for p in scene.links) > 0  # the episode has links to draw
    assert all(scene.arena == pytest.approx(env.half_side) and scene.aoi is not None for scene in scenes)
    # A delivered answer goes back along a delivered request, the other way.
    for scene in scenes:
        request, answer = scene.links
        requests = {tuple(pair) for pair in request.delivered}
        assert all((b, a) in requests for a, b in answer.delivered) or not len(answer.delivered)
        assert len(request.delivered) + len(request.failed) <= N


def test_transmissions_of_a_two_way_step_where_an_answer_collides():
    """Environment 0: robot 0 asks robot 1 (100 m east), robot 2 asks robot 3 (30 m away, 60 m north
    of robot 0); both requests pass, but robot 3's answer drowns robot 1's at robot 0 (60 m against
    100 m), which overhears it instead. The other robots are kilometres away; environment 1's eight
    requests are not drawn."""
    env = _env()
    env.reset(seed=SEED)
    state = env.get_state()
    far = [[3000.0 + 500.0 * k, 3000.0] for k in range(N - 4)]
    state["pos"][0] = torch.tensor([[0.0, 0.0], [100.0, 0.0], [0.0, 90.0], [0.0, 60.0], *far])
    env.set_state(state)
    target = torch.full((ENVS, N), -1, dtype=torch.long)
    target[0, 0], target[0, 2], target[1] = 1, 3, (torch.arange(N) + 1) % N
    env.step(torch.where(target >= 0, (target - torch.arange(N)) % N, 0))
    request, answer = transmissions(env)
    assert request.delivered.tolist() == [[0, 1], [2, 3]]
    assert len(request.overheard) == 0 and len(request.failed) == 0
    assert answer.delivered.tolist() == [[3, 2]]
    assert answer.failed.tolist() == [[1, 0]]
    assert answer.overheard.tolist() == [[3, 0]]
    assert transmissions(object()) is None  # a task without transmissions: nothing drawn


def test_frames_draw_the_links_and_the_aoi_panel(tmp_path: Path):
    env = _env()
    scenes = episode_scenes(env, expert_policy("mst", SEED), SEED)
    gif = tmp_path / "dd.gif"
    gif.write_bytes(encode(episode_frames(env, scenes), ".gif", 10))
    frames = iio.imread(gif, index=None)
    assert frames.shape[0] == STEPS and frames.shape[-1] == 3
    assert frames.shape[1] > frames.shape[2]  # the AoI panel below the square scene
    for frame, scene in zip(frames, scenes, strict=True):
        request = scene.links[0]
        blue = _pixels_near(frame, PHASE_COLOURS[0])
        assert (blue > 20) == bool(len(request.delivered)), (blue, request)
        light = _pixels_near(frame, OVERHEARD_COLOURS[0])
        assert (light > 20) == bool(len(request.overheard)), (light, request)
    assert len({frame.tobytes() for frame in frames}) == STEPS


def _scene(links: list[PhaseLinks]) -> Scene:
    pos = np.array([[-100.0, -100.0], [100.0, 100.0], [100.0, -100.0]])
    return Scene(pos, None, None, None, 0.0, np.zeros((0, 2), dtype=np.int64), arena=150.0, links=links, aoi=1.5)


def test_failed_attempts_red_and_answers_in_their_own_colour():
    none = np.zeros((0, 2), dtype=np.int64)
    one = np.array([[0, 1]])
    quiet = draw(_scene([PhaseLinks(none, none, none)]), 0, 200.0, None, 0.0)
    failed = draw(_scene([PhaseLinks(none, none, one)]), 0, 200.0, None, 0.0)
    two_quiet = draw(_scene([PhaseLinks(none, none, none)] * 2), 0, 200.0, None, 0.0)
    answered = draw(_scene([PhaseLinks(none, none, none), PhaseLinks(one, none, none)]), 0, 200.0, None, 0.0)
    legend_red = _pixels_near(quiet, FAILED_COLOUR)  # the legend's own swatch
    assert _pixels_near(failed, FAILED_COLOUR) > legend_red + 50
    assert _pixels_near(answered, PHASE_COLOURS[1]) > _pixels_near(two_quiet, PHASE_COLOURS[1]) + 50
    assert _pixels_near(answered, PHASE_COLOURS[0]) == _pixels_near(two_quiet, PHASE_COLOURS[0])


def test_render_cli_draws_an_expert_episode(tmp_path: Path):
    run, gif = tmp_path / "run", tmp_path / "episode.gif"
    run.mkdir()
    config = {
        "name": "dd_render",
        "task": {"name": "data_distribution", "n_agents": N, "num_envs": 1, "max_steps": STEPS},
        "model": {"name": "actor_critic"},
        "learner": {"name": "ppo"},
    }
    (run / "config.yaml").write_text(yaml.safe_dump(config))
    assert main(["render", str(run), "-o", str(gif), "--policy", "mst"]) == 0
    frames = iio.imread(gif, index=None)
    assert frames.shape[0] == STEPS and frames.shape[1] > frames.shape[2]
