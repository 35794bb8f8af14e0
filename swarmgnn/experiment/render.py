"""Headless episode videos of any task, drawn with matplotlib from the env's state and graphs.

One renderer for every registered task: it reads only what every `TeamEnv` gives. Each frame
shows environment 0 of a one-environment batch:

- the robots at `state["world_pos"]` where the task has it (positions in the world when `pos`
  is in another frame, as navigation's goal frames), else `state["pos"]` `[B, N, 2]`; sized by
  the task's robot radius where it has one (VMAS), else as dots;
- their velocities `state["vel"]` as arrows, where the state has them;
- the goal `state["goal"]` `[B, 2]` or the robots' own goals `state["goals"]` `[B, N, 2]`;
- the obstacle `state["obstacle"]` `[B, 2]` with `state["obstacle_radius"]` `[B]`;
- task allocation's tasks `state["tasks"]` `[B, T, 2]` (open ones, `state["task_open"]`, filled;
  closed ones as rings) and its boxes `state["boxes"]` `[B, O, 2]` of `state["box_size"]`;
- the communication edges between robots of `env.graph_builder(obs)` (edges to landmark nodes
  are left out);
- a waypoint graph, where the state has `node_pos` `[B, M, 2]`, `node_valid` `[B, M]` and
  `unvisited` `[B, M]` (coverage): its motion edges (`neighbors` `[B, M, 4]`) thin grey, the
  unvisited points of interest red, the other waypoints light blue; waypoints not yet `known`
  `[B, M]` (exploration) very faint and without edges. The robots are then green dots over each
  robot's route so far (its positions in the frames up to this one), a line of its own colour;
- the square arena `[-h, h]^2` where the state has its half side `state["half_side"]` `[B]`;
- the transmissions of the step, where the env keeps them (data distribution): `env.last_target`
  `[B, N]` (whom each robot addressed, -1 silent) and `env.last_phases`, one object per
  transmission phase with `sender`, `direct` and `delivered` `[B, N]` (`transmissions`). Frame t
  shows the robots where step t found them and the links of step t as arrows sender -> receiver:
  the first phase's addressed deliveries dark blue, the answers of a two-way step's second phase
  (every addressed receiver answers its sender) green, all arcs bent the same way round so that a
  request and its answer lie side by side; receptions overheard by robots that were not addressed in a
  lighter shade of their phase's colour; attempted transmissions that did not arrive (addressed
  but not delivered, collisions) red, answers dashed. The robots are then black dots;
- the age of information, where the step's info has `info["aoi"]` `[B]`: in the title and as a
  curve over the episode in a panel below the scene.

The view is square and of one size for the whole episode (the largest extent of the robots,
goals, obstacle and waypoints in any frame); each frame centres it on what that frame shows, so
it follows a team that wanders far (point_flocking). Views of the VMAS tasks are at least their
arena; a waypoint graph's view is its own extent, its dots sized by its spacing.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import imageio.v3 as iio
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
from matplotlib.collections import EllipseCollection, LineCollection  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import FancyArrowPatch  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

from swarmgnn.core.env import Observation, StepResult, TeamEnv  # noqa: E402
from swarmgnn.core.errors import ConfigError  # noqa: E402
from swarmgnn.experiment.build import build_task  # noqa: E402
from swarmgnn.experiment.config import ExperimentConfig  # noqa: E402
from swarmgnn.experiment.evaluate import TRAINED, Policy, expert_policy, load_trained_net, trained_policy  # noqa: E402
from swarmgnn.experiment.layout import check_output, write_output  # noqa: E402

FORMATS = (".gif", ".mp4")
MAX_FPS = 100  # a GIF frame lasts a whole number of 10 ms ticks
MIN_HALF_WIDTH = 1.2  # the VMAS tasks' arena is [-1, 1]^2; smaller views only zoom in on a tight team
FIGURE_INCHES, DPI = 4, 80
MAX_FIGURE_INCHES, WAYPOINTS_PER_INCH = 10, 16  # large waypoint graphs get larger frames, up to this
LINK_FIGURE_INCHES = 5  # frames that show transmissions: room for the arrows' heads
AXES_SHARE = 0.9  # about the share of the figure's side the axes take (tight layout, title)
WAYPOINT_COLOURS = {"unvisited": "tab:red", "other": "lightskyblue", "hidden": "0.9"}
PHASE_COLOURS = ("#1f4e9c", "#2ca02c")  # addressed deliveries of the first phase (requests), the second (answers)
OVERHEARD_COLOURS = ("#9db8e3", "#a8dba8")  # the same hues, lighter: receptions that were not addressed
FAILED_COLOUR = "#d62728"  # tab:red
LINK_BEND = 0.1  # arc3 curvature of the link arrows: i -> j and j -> i bend to opposite sides
AOI_PANEL_SHARE = 0.3  # the AoI panel's height, a share of the scene's side


@dataclass
class WaypointView:
    """Environment 0's waypoint graph in one frame: its valid waypoints only, as numpy arrays."""

    pos: np.ndarray  # [M, 2]
    edges: np.ndarray  # [E, 2] waypoint indices, each motion edge once, between known waypoints
    unvisited: np.ndarray  # [M] bool: points of interest not yet visited
    known: np.ndarray  # [M] bool: all True but in exploration

    def spacing(self) -> float:
        """The typical distance between neighbouring waypoints (the median edge length; 0 without edges)."""
        if not len(self.edges):
            return 0.0
        return float(np.median(np.linalg.norm(self.pos[self.edges[:, 0]] - self.pos[self.edges[:, 1]], axis=1)))


def waypoint_view(state: dict[str, torch.Tensor]) -> WaypointView | None:
    """The waypoint graph of environment 0 where the state has one (`node_pos`, `node_valid`,
    `unvisited`; `neighbors` and `known` where it has them), else None."""
    if not {"node_pos", "node_valid", "unvisited"} <= set(state):
        return None
    valid = state["node_valid"][0].cpu().numpy()
    known = state["known"][0].cpu().numpy() & valid if "known" in state else valid.copy()
    index = np.cumsum(valid) - 1  # padded node id -> id among the valid ones
    edges = np.zeros((0, 2), dtype=np.int64)
    if "neighbors" in state:
        neighbors = state["neighbors"][0].cpu().numpy()  # [M, K], -1 where none
        source = np.broadcast_to(np.arange(len(neighbors))[:, None], neighbors.shape)
        target = np.clip(neighbors, 0, None)
        keep = (neighbors > source) & known[source] & known[target]  # each undirected edge once
        edges = np.stack([index[source[keep]], index[target[keep]]], axis=1)
    return WaypointView(
        state["node_pos"][0].cpu().double().numpy()[valid],
        edges,
        state["unvisited"][0].cpu().numpy()[valid],
        known[valid],
    )


@dataclass
class PhaseLinks:
    """Environment 0's links in one transmission phase, each `[K, 2]` robot indices (from, to)."""

    delivered: np.ndarray  # addressed messages that arrived: sender -> addressee
    overheard: np.ndarray  # messages received by a robot they were not addressed to: sender -> receiver
    failed: np.ndarray  # addressed messages that did not arrive: sender -> addressee

    def count(self) -> int:
        """All links of the phase."""
        return len(self.delivered) + len(self.overheard) + len(self.failed)


def _pairs(source: torch.Tensor, target: torch.Tensor) -> np.ndarray:
    """`[K, 2]` int64 of two `[K]` index tensors."""
    return torch.stack([source, target], dim=1).cpu().numpy().astype(np.int64).reshape(-1, 2)


def transmissions(env: TeamEnv) -> list[PhaseLinks] | None:
    """The links of environment 0 in the env's last step, one `PhaseLinks` per transmission phase,
    where the env keeps `last_target` `[B, N]` and `last_phases` (data distribution), else None.

    A phase's receptions are read off its `sender` `[B, N]` (whose message each robot received, -1
    none) and `direct` (whether the robot was that message's addressee). Its attempts are the first
    phase's `last_target`; in every later phase each addressed receiver of the phase before answers
    its sender (the two-way protocol). An attempt failed where its phase's `delivered` is False.
    """
    target, phases = getattr(env, "last_target", None), getattr(env, "last_phases", None)
    if target is None or phases is None:
        return None
    attempted = target[0]
    robots = torch.arange(attempted.numel(), device=attempted.device)
    links = []
    for phase in phases:
        sender, direct, delivered = phase.sender[0], phase.direct[0].bool(), phase.delivered[0].bool()
        heard = sender >= 0
        tried = attempted >= 0
        links.append(
            PhaseLinks(
                delivered=_pairs(sender[heard & direct], robots[heard & direct]),
                overheard=_pairs(sender[heard & ~direct], robots[heard & ~direct]),
                failed=_pairs(robots[tried & ~delivered], attempted[tried & ~delivered]),
            )
        )
        attempted = torch.where(heard & direct, sender, torch.full_like(sender, -1))
    return links


@dataclass
class Scene:
    """What one frame shows of environment 0, as numpy arrays."""

    pos: np.ndarray  # [N, 2]
    vel: np.ndarray | None  # [N, 2]
    goals: np.ndarray | None  # [G, 2]
    obstacle: np.ndarray | None  # [2]
    obstacle_radius: float
    edges: np.ndarray  # [E, 2] robot indices
    tasks: np.ndarray | None = None  # [T, 2]
    task_open: np.ndarray | None = None  # [T] bool
    boxes: np.ndarray | None = None  # [O, 2] centres
    box_size: np.ndarray | None = None  # [O, 2] lengths along x and y
    waypoints: WaypointView | None = None
    arena: float | None = None  # the half side of the square arena [-h, h]^2
    links: list[PhaseLinks] | None = None  # the step's transmissions, one entry per phase
    aoi: float | None = None  # the age of information after the step

    def points(self) -> np.ndarray:
        """Every point the view should hold: robots, goals, tasks, waypoints, the arena and the obstacles' extents."""
        parts = [self.pos]
        if self.arena is not None:
            parts.append(np.array([[-self.arena, -self.arena], [self.arena, self.arena]]))
        if self.waypoints is not None:
            parts.append(self.waypoints.pos)
        if self.goals is not None:
            parts.append(self.goals)
        if self.tasks is not None:
            parts.append(self.tasks)
        if self.boxes is not None and self.box_size is not None:
            parts += [self.boxes - self.box_size / 2, self.boxes + self.box_size / 2]
        if self.obstacle is not None:
            r = self.obstacle_radius
            parts.append(self.obstacle + np.array([[-r, -r], [r, r]]))
        return np.concatenate(parts)


def scene_of(env: TeamEnv, obs: Observation) -> Scene:
    """The state and communication graph of environment 0 of `env`."""
    state = env.state()
    pos = state.get("world_pos", state["pos"])[0].cpu().double().numpy()
    vel = state["vel"][0].cpu().double().numpy() if "vel" in state else None
    if "goals" in state:
        goals = state["goals"][0].cpu().double().numpy().reshape(-1, 2)
    elif "goal" in state:
        goals = state["goal"][0].cpu().double().numpy().reshape(-1, 2)
    else:
        goals = None
    obstacle, radius = None, 0.0
    if "obstacle" in state:
        obstacle = state["obstacle"][0].cpu().double().numpy()
        radius = float(state["obstacle_radius"][0]) if "obstacle_radius" in state else 0.0

    def numpy(key: str) -> np.ndarray | None:
        return state[key][0].cpu().numpy() if key in state else None

    return Scene(
        pos,
        vel,
        goals,
        obstacle,
        radius,
        robot_edges(env, obs),
        tasks=numpy("tasks"),
        task_open=numpy("task_open"),
        boxes=numpy("boxes"),
        box_size=numpy("box_size"),
        waypoints=waypoint_view(state),
        arena=float(state["half_side"][0]) if "half_side" in state else None,
    )


def add_step(scene: Scene, env: TeamEnv, result: StepResult) -> Scene:
    """`scene` (environment 0 before a step) with what the step did: its transmissions
    (`transmissions`) and the age of information it left (`info["aoi"]`), where the env reports them."""
    scene.links = transmissions(env)
    if "aoi" in result.info:
        scene.aoi = float(result.info["aoi"][0])
    return scene


def robot_edges(env: TeamEnv, obs: Observation) -> np.ndarray:
    """The robot-robot edges of environment 0 of the env's graph, `[E, 2]` as robot indices (no self loops)."""
    graph = env.graph_builder(obs)
    robots = graph.agent_index[0]  # node ids of environment 0's robots, in robot order
    robot_of_node = torch.full((graph.x.shape[0],), -1, dtype=torch.long, device=robots.device)
    robot_of_node[robots] = torch.arange(robots.numel(), device=robots.device)
    ends = robot_of_node[graph.edge_index]  # [2, E]
    keep = (ends >= 0).all(dim=0) & (ends[0] != ends[1])
    return ends[:, keep].t().cpu().numpy()


def half_width(scenes: list[Scene]) -> float:
    """Half the side of the square view: the largest half-extent of any frame, with a margin; at
    least the VMAS arena unless the frames show a waypoint graph."""
    largest = max(float(np.ptp(scene.points(), axis=0).max()) / 2 for scene in scenes)
    if any(scene.waypoints is not None for scene in scenes):
        spacing = max(scene.waypoints.spacing() for scene in scenes if scene.waypoints is not None)
        return 1.05 * largest + spacing
    return max(MIN_HALF_WIDTH, 1.1 * largest + 0.1)


def figure_inches(scenes: list[Scene], half: float) -> float:
    """The frames' side in inches: `FIGURE_INCHES` (`LINK_FIGURE_INCHES` where they show
    transmissions), or one inch per `WAYPOINTS_PER_INCH` waypoint spacings across the view where
    that is more (up to `MAX_FIGURE_INCHES`)."""
    spacings = [scene.waypoints.spacing() for scene in scenes if scene.waypoints is not None]
    if not spacings or max(spacings) <= 0:
        return LINK_FIGURE_INCHES if any(scene.links is not None for scene in scenes) else FIGURE_INCHES
    across = 2 * half / max(spacings)
    return float(np.clip(across / WAYPOINTS_PER_INCH, FIGURE_INCHES, MAX_FIGURE_INCHES))


def draw_waypoints(ax: plt.Axes, view: WaypointView, trail: np.ndarray | None, half: float, inches: float) -> float:
    """The waypoint graph and the robots' routes `trail` `[T, N, 2]` onto `ax` (a view of half side
    `half` on a figure of side `inches`); returns the robots' marker size (points^2), twice the
    waypoints' across."""
    spacing_points = (view.spacing() or half / 10) * AXES_SHARE * 72 * inches / (2 * half)
    across = float(np.clip(0.45 * spacing_points, 1.0, 6.0))  # a waypoint dot's diameter in points
    if len(view.edges):
        ax.add_collection(LineCollection(view.pos[view.edges], colors="0.7", linewidths=0.5, zorder=1))
    groups = {
        "hidden": ~view.known,
        "other": view.known & ~view.unvisited,
        "unvisited": view.known & view.unvisited,
    }
    for name, members in groups.items():
        ax.scatter(*view.pos[members].T, s=across**2, color=WAYPOINT_COLOURS[name], linewidths=0, zorder=2)
    if trail is not None and len(trail) > 1:
        routes = np.ascontiguousarray(trail.transpose(1, 0, 2))  # [N, T, 2]
        colours = plt.get_cmap("tab10")(np.arange(len(routes)) % 10)
        ax.add_collection(LineCollection(routes, colors=colours, linewidths=1.2, alpha=0.8, zorder=2.5))
    return (2 * across) ** 2


def draw_links(ax: plt.Axes, pos: np.ndarray, links: list[PhaseLinks]) -> None:
    """The step's transmissions between the robots at `pos` `[N, 2]` onto `ax`, as arrows (module
    docstring); a legend of the kinds above the axes."""
    for index, phase in enumerate(links):
        colour = PHASE_COLOURS[min(index, len(PHASE_COLOURS) - 1)]
        light = OVERHEARD_COLOURS[min(index, len(OVERHEARD_COLOURS) - 1)]
        style = "-" if index == 0 else "--"
        kinds = (
            (phase.overheard, light, 0.8, "-", 4.0),
            (phase.failed, FAILED_COLOUR, 1.2, style, 5.0),
            (phase.delivered, colour, 1.5, "-", 6.0),
        )
        for pairs, line_colour, width, line_style, zorder in kinds:
            for source, target in pairs:
                arrow = FancyArrowPatch(
                    tuple(pos[source]), tuple(pos[target]),
                    arrowstyle="-|>", mutation_scale=8, shrinkA=3, shrinkB=3,
                    connectionstyle=f"arc3,rad={LINK_BEND}", color=line_colour,
                    linewidth=width, linestyle=line_style, zorder=zorder,
                )  # fmt: skip
                ax.add_patch(arrow)
    labels = ["request", "answer"][: len(links)] if len(links) > 1 else ["delivered"]
    handles = [Line2D([], [], color=PHASE_COLOURS[i], linewidth=1.5) for i in range(len(labels))]
    handles += [Line2D([], [], color=OVERHEARD_COLOURS[0], linewidth=1.2), Line2D([], [], color=FAILED_COLOUR)]
    ax.legend(
        handles, [*labels, "overheard", "failed"], loc="lower center", bbox_to_anchor=(0.5, 1.0),
        ncol=len(handles), fontsize=6, frameon=False, handlelength=1.5, columnspacing=1.0, borderaxespad=0.2,
    )  # fmt: skip


def draw_aoi(ax: plt.Axes, aoi: np.ndarray, step: int) -> None:
    """The age of information `aoi` `[T]` of the whole episode onto `ax`: its axes span the episode,
    the curve runs up to `step`, a dot marks it."""
    ax.plot(np.arange(step + 1), aoi[: step + 1], color="tab:purple", linewidth=1.2)
    ax.scatter([step], [aoi[step]], s=10, color="tab:purple", zorder=3)
    ax.set_xlim(0, max(len(aoi) - 1, 1))
    ax.set_ylim(0, 1.05 * float(np.nanmax(aoi)) or 1.0)
    ax.set_ylabel("AoI", fontsize=7)
    ax.set_xlabel("step", fontsize=7, labelpad=1)
    ax.tick_params(labelsize=6, length=2, pad=1)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))


def draw(
    scene: Scene,
    step: int,
    half: float,
    robot_radius: float | None,
    arrow_scale: float,
    trail: np.ndarray | None = None,
    inches: float = FIGURE_INCHES,
    aoi: np.ndarray | None = None,
) -> np.ndarray:
    """One frame `[H, W, 3]` uint8 of width `inches` * `DPI` pixels (square, or taller by the AoI
    panel where `aoi` `[T]`, the episode's age of information, is given); `trail` `[T, N, 2]`: the
    robots' positions up to this frame (drawn as their routes where the scene has a waypoint graph)."""
    if aoi is not None:
        fig, (ax, aoi_ax) = plt.subplots(
            2, 1, figsize=(inches, inches * (1 + AOI_PANEL_SHARE)), dpi=DPI,
            gridspec_kw={"height_ratios": [1, AOI_PANEL_SHARE]},
        )  # fmt: skip
        draw_aoi(aoi_ax, aoi, step)
    else:
        fig, ax = plt.subplots(figsize=(inches, inches), dpi=DPI)
    pos = scene.pos
    robot_size, robot_colour = 12.0, "tab:blue"
    if scene.waypoints is not None:
        robot_size, robot_colour = draw_waypoints(ax, scene.waypoints, trail, half, inches), "tab:green"
    if scene.arena is not None:
        side = 2 * scene.arena
        ax.add_patch(plt.Rectangle((-scene.arena, -scene.arena), side, side, fill=False, color="0.6", zorder=1))
    if scene.links is not None:
        draw_links(ax, pos, scene.links)
        robot_size, robot_colour = 16.0, "black"
    if len(scene.edges):
        ax.add_collection(LineCollection(pos[scene.edges], colors="0.7", linewidths=0.6, zorder=1))
    if scene.goals is not None:
        ax.scatter(scene.goals[:, 0], scene.goals[:, 1], s=40, marker="*", color="tab:green", zorder=2)
    if scene.obstacle is not None:
        ax.add_patch(plt.Circle(tuple(scene.obstacle), scene.obstacle_radius, color="tab:red", zorder=2))
    if scene.boxes is not None and scene.box_size is not None:
        for centre, size in zip(scene.boxes, scene.box_size, strict=True):
            ax.add_patch(plt.Rectangle(tuple(centre - size / 2), size[0], size[1], color="tab:red", zorder=2))
    if scene.tasks is not None:
        is_open = scene.task_open if scene.task_open is not None else np.ones(len(scene.tasks), dtype=bool)
        ax.scatter(*scene.tasks[is_open].T, s=30, color="tab:green", zorder=2)
        ax.scatter(*scene.tasks[~is_open].T, s=30, facecolors="none", edgecolors="0.6", zorder=2)
    if robot_radius is not None:
        size = np.full(len(pos), 2 * robot_radius)
        circles = EllipseCollection(
            size, size, np.zeros(len(pos)), units="xy", offsets=pos, offset_transform=ax.transData
        )
        circles.set(color=robot_colour, zorder=3)
        ax.add_collection(circles)
    else:
        ax.scatter(pos[:, 0], pos[:, 1], s=robot_size, color=robot_colour, zorder=3)
    if scene.vel is not None and arrow_scale > 0:
        arrows = scene.vel * arrow_scale
        ax.quiver(
            pos[:, 0], pos[:, 1], arrows[:, 0], arrows[:, 1],
            angles="xy", scale_units="xy", scale=1, color="tab:orange", width=0.004, zorder=4,
        )  # fmt: skip
    low, high = scene.points().min(axis=0), scene.points().max(axis=0)
    centre = (low + high) / 2
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    title = f"step {step}"
    if scene.waypoints is not None:
        title += f", {int(scene.waypoints.unvisited.sum())} points of interest left"
    if scene.aoi is not None:
        title += f", AoI {scene.aoi:.2f}"
    ax.set_title(title, fontsize=9, pad=14 if scene.links is not None else None)
    fig.tight_layout()
    fig.canvas.draw()
    image = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    plt.close(fig)
    return image


def check_video_output(out: Path, fps: int) -> None:
    """Refuse an output path or frame rate `render_episode` cannot write, before anything runs."""
    if not 1 <= fps <= MAX_FPS:
        raise ConfigError("--fps", f"must be in [1, {MAX_FPS}], got {fps}")
    check_output(out, "--out", FORMATS)
    if out.suffix == ".mp4":
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            message = "MP4 needs imageio[ffmpeg] (pip install imageio-ffmpeg); .gif works as is"
            raise ConfigError("--out", message) from None


def encode(frames: list[np.ndarray], suffix: str, fps: int) -> bytes:
    """The frames as a GIF (looping, 1/fps s per frame) or MP4 file's bytes."""
    if suffix == ".gif":
        return iio.imwrite("<bytes>", np.stack(frames), extension=".gif", duration=round(1000 / fps), loop=0)
    return iio.imwrite("<bytes>", np.stack(frames), extension=".mp4", fps=fps)


@torch.no_grad()
def episode_video(
    config: ExperimentConfig,
    run_dir: Path,
    policy_name: str,
    n_agents: int,
    seed: int,
    fps: int,
    suffix: str = ".gif",
    max_frames: int | None = None,
    checkpoint: Path | None = None,
) -> bytes:
    """One episode (`n_agents` robots, episode seed `seed`) of `policy_name` (the run's trained policy,
    from `checkpoint` or its last.pt, or a registered expert) as a GIF or MP4 file's bytes (`suffix`):
    one frame per step, until the episode ends, `task.max_steps` or `max_frames`."""
    torch.set_num_threads(config.threads)
    env = build_task(config.task, seed=seed, n_agents=n_agents, num_envs=1)
    if policy_name == TRAINED:
        policy = trained_policy(load_trained_net(config, run_dir, env, checkpoint))
    else:
        policy = expert_policy(policy_name, seed, field="--policy")
    scenes = episode_scenes(env, policy, seed, max_frames)
    return encode(episode_frames(env, scenes), suffix, fps)


def episode_scenes(env: TeamEnv, policy: Policy, seed: int, max_frames: int | None = None) -> list[Scene]:
    """One scene of environment 0 per step of an episode of `policy` from `env.reset(seed=seed)`,
    until environment 0's episode ends, `env.max_steps` or `max_frames` (`add_step`: with what each
    step did)."""
    obs = env.reset(seed=seed)
    scenes = []
    for _ in range(min(env.max_steps, max_frames or env.max_steps)):
        scene = scene_of(env, obs)
        result = env.step(policy(obs, env))
        scenes.append(add_step(scene, env, result))
        obs = result.obs
        if bool(result.done[0]):
            break
    return scenes


def episode_frames(env: TeamEnv, scenes: list[Scene]) -> list[np.ndarray]:
    """The frames of `scenes` of `env` (`draw`), in one view and of one size for the whole episode."""
    radius = getattr(getattr(env, "scenario", None), "agent_radius", None)
    half = half_width(scenes)
    speeds = [float(np.linalg.norm(s.vel, axis=1).max()) for s in scenes if s.vel is not None and len(s.vel)]
    top_speed = max(speeds, default=0.0)
    arrow_scale = 0.15 * half / top_speed if top_speed > 0 else 0.0  # the fastest robot's arrow: 15% of the view
    robot_radius = float(radius) if radius is not None else None
    trail = np.stack([scene.pos for scene in scenes])  # [T, N, 2]
    inches = figure_inches(scenes, half)
    has_aoi = bool(scenes) and all(scene.aoi is not None for scene in scenes)
    aoi = np.array([scene.aoi for scene in scenes], dtype=np.float64) if has_aoi else None
    return [
        draw(scene, step, half, robot_radius, arrow_scale, trail[: step + 1], inches, aoi)
        for step, scene in enumerate(scenes)
    ]


def render_episode(
    config: ExperimentConfig, run_dir: Path, out: Path, policy_name: str, n_agents: int, seed: int, fps: int
) -> Path:
    """Render one episode of `policy_name` into the GIF or MP4 `out` (`episode_video`). Returns `out`."""
    check_video_output(out, fps)
    data = episode_video(config, run_dir, policy_name, n_agents, seed, fps, out.suffix)
    write_output(out, "--out", lambda f: f.write(data))
    return out
