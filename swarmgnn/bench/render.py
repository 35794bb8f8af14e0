"""`swarmgnn bench render`: robot-centred images per second of `sensors.robot_crops` vs VMAS's renderer.

The scene: in a 2 x 2 arena ([-1, 1]^2), 3 robots (circles of radius 0.05), 10 tasks (circles
of radius 0.05) and 10 box obstacles (sides 0.1 to 0.3), drawn obstacles, then tasks, then
robots over a white background. Each robot gets a 64 x 64 RGB image of the `FOV` = 0.5 wide
square around it, in each of `IMAGE_DTYPES`: uint8 (what the task_allocation env observes,
and what VMAS's frames hold) and float32 in [0, 1].

swarmgnn: one `robot_crops` call for all B x 3 images of B environments, each with its own
random scene, by each of `DRAWINGS` (the compiled painter, the CPU default, and the vectorized
torch drawing, used on other devices). The reference, in the same process: a VMAS
`BaseScenario` with the same entities (`make_box_scenario`), one environment, rendered
headless by VMAS's own `env.render(mode="rgb_array")` (pyglet, OpenGL), then per robot a numpy
slice of the frame (padded with the background where a crop leaves it), resized to 64 x 64 by
a nearest-pixel lookup, as uint8 [3, 64, 64] or turned into float32. Two frame sizes:
`MATCHED_FRAME` = 256 pixels for the arena, where a crop is 64 frame pixels (the resize is the
identity; VMAS's fastest case, the ratio `vs_vmas`), and VMAS's default 700 x 700 viewer
(`vs_vmas_default_frame`); each ratio is against VMAS's images of the same dtype. Both sides
run on `threads` torch threads (1 by default; the compiled painter always runs on one).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import Tensor

from swarmgnn.bench import machine, settings
from swarmgnn.bench.results import ResultFiles, heading, write_results
from swarmgnn.experiment.timing import timed_calls
from swarmgnn.sensors import Boxes, Circles, Scene, robot_crops

N_ROBOTS, N_TASKS, N_BOXES = 3, 10, 10
ROBOT_RADIUS, TASK_RADIUS = 0.05, 0.05
BOX_SIDES = (0.1, 0.3)  # each side drawn uniformly in this range
FOV, SIZE = 0.5, 64
ARENA = 1.0  # entities in [-ARENA, ARENA]^2; robots kept ROBOT_MARGIN inside it
ROBOT_MARGIN = 0.2  # so that VMAS's view, which zooms out to fit the robots, stays [-1, 1]^2
OBSTACLE, TASK, ROBOT = (0.25, 0.25, 0.25), (0.25, 0.75, 0.25), (0.25, 0.25, 0.75)  # VMAS's GRAY, GREEN, BLUE
IMAGE_DTYPES = ("uint8", "float32")
DRAWINGS = ("compiled", "torch")
FULL = settings.FULL["render"]
PACKAGES = ("vmas",)
MATCHED_FRAME = round(2 * ARENA * SIZE / FOV)  # 256: a FOV wide crop is SIZE frame pixels
DEFAULT_FRAME = 700  # VMAS's default viewer size


def random_scene(num_envs: int, generator: torch.Generator) -> tuple[Scene, Tensor]:
    """B random scenes of the benchmark (boxes, tasks, robots) and the robots' positions [B, 3, 2]."""
    b = num_envs

    def uniform(*shape: int, low: float, high: float) -> Tensor:
        return torch.rand(shape, generator=generator) * (high - low) + low

    boxes = Boxes.of(
        uniform(b, N_BOXES, 2, low=-ARENA, high=ARENA),
        uniform(b, N_BOXES, 2, low=BOX_SIDES[0] / 2, high=BOX_SIDES[1] / 2),
        OBSTACLE,
    )
    tasks = Circles.of(uniform(b, N_TASKS, 2, low=-ARENA, high=ARENA), TASK_RADIUS, TASK)
    robots = uniform(b, N_ROBOTS, 2, low=-ARENA + ROBOT_MARGIN, high=ARENA - ROBOT_MARGIN)
    return Scene((boxes, tasks, Circles.of(robots, ROBOT_RADIUS, ROBOT))), robots


def make_box_scenario(seed: int, frame_pixels: int) -> Any:
    """A VMAS `BaseScenario` with the benchmark's robots, tasks (landmarks) and box obstacles,
    its view of the arena `frame_pixels` square."""
    from vmas.simulator.core import Agent, Box, Landmark, Sphere, World
    from vmas.simulator.scenario import BaseScenario

    class BoxScenario(BaseScenario):
        def make_world(self, batch_dim: int, device: torch.device, **kwargs: Any) -> World:
            generator = torch.Generator().manual_seed(seed)
            self.viewer_size = (frame_pixels, frame_pixels)
            self.viewer_zoom = ARENA
            world = World(batch_dim, device)
            for i in range(N_ROBOTS):
                world.add_agent(Agent(name=f"robot_{i}", shape=Sphere(ROBOT_RADIUS), color=ROBOT))
            for i in range(N_TASKS):
                world.add_landmark(Landmark(name=f"task_{i}", collide=False, shape=Sphere(TASK_RADIUS), color=TASK))
            for i in range(N_BOXES):
                length, width = torch.rand(2, generator=generator) * (BOX_SIDES[1] - BOX_SIDES[0]) + BOX_SIDES[0]
                box = Box(length=float(length), width=float(width))
                world.add_landmark(Landmark(name=f"obstacle_{i}", collide=True, shape=box, color=OBSTACLE))
            self.generator = generator
            return world

        def reset_world_at(self, env_index: int | None = None) -> None:
            batch = self.world.batch_dim
            for entity in self.world.agents:
                low, high = -ARENA + ROBOT_MARGIN, ARENA - ROBOT_MARGIN
                pos = torch.rand(batch, 2, generator=self.generator) * (high - low) + low
                entity.set_pos(pos.to(self.world.device), batch_index=env_index)
            for entity in self.world.landmarks:
                pos = torch.rand(batch, 2, generator=self.generator) * 2 * ARENA - ARENA
                entity.set_pos(pos.to(self.world.device), batch_index=env_index)

        def observation(self, agent: Agent) -> Tensor:
            return agent.state.pos

        def reward(self, agent: Agent) -> Tensor:
            return torch.zeros(self.world.batch_dim, device=self.world.device)

    return BoxScenario()


class VmasCrops:
    """VMAS's renderer as an image sensor: `env.render(mode="rgb_array")` of environment 0 into a
    `frame_pixels` square frame, one `SIZE` x `SIZE` crop per robot sliced out of it."""

    def __init__(self, frame_pixels: int, seed: int = 0) -> None:
        import vmas

        scenario = make_box_scenario(seed, frame_pixels)
        self.env = vmas.make_env(scenario, num_envs=1, device="cpu", continuous_actions=True, seed=seed)
        self.env.reset()
        frame = self.frame()
        self.frame_shape = frame.shape
        self.pixels_per_unit = frame.shape[1] / (2 * ARENA)
        self.half = round(FOV / 2 * self.pixels_per_unit)  # a crop's half width in frame pixels
        # The nearest frame pixel for each crop pixel (the identity where 2 * half == SIZE).
        self.lookup = ((np.arange(SIZE) + 0.5) * (2 * self.half) / SIZE).astype(np.int64)

    def frame(self) -> np.ndarray:
        """[H, W, 3] uint8: VMAS's frame of environment 0."""
        return self.env.render(mode="rgb_array", visualize_when_rgb=False)

    def crops(self, dtype: str = "float32") -> np.ndarray:
        """[3, 3, SIZE, SIZE] `dtype` (uint8, or float32 in [0, 1]): one frame, cropped around
        each robot."""
        frame = self.frame()
        h = self.half
        padded = np.pad(frame, ((h, h), (h, h), (0, 0)), constant_values=255)
        out = np.empty((N_ROBOTS, 3, SIZE, SIZE), dtype=dtype)
        for i, agent in enumerate(self.env.world.agents):
            x, y = agent.state.pos[0].tolist()
            col = round((x + ARENA) * self.pixels_per_unit)  # padded frame: + h - h
            row = round((ARENA - y) * self.pixels_per_unit)
            window = padded[row : row + 2 * h, col : col + 2 * h][self.lookup][:, self.lookup].transpose(2, 0, 1)
            out[i] = window if dtype == "uint8" else window / np.float32(255)
        return out


def bench_size(num_envs: int, seconds: float, dtype: str, drawing: str) -> dict[str, Any]:
    """swarmgnn's images/s at B = `num_envs` (one `robot_crops` call per B x 3 images) in image
    `dtype`, by `drawing`."""
    scene, robots = random_scene(num_envs, torch.Generator().manual_seed(num_envs))
    out = getattr(torch, dtype)

    def draw() -> Tensor:
        return robot_crops(scene, robots, FOV, SIZE, dtype=out, backend=drawing)

    calls, elapsed = timed_calls(draw, seconds, min_iters=3)
    images = num_envs * N_ROBOTS
    return {
        "num_envs": num_envs,
        "n_robots": N_ROBOTS,
        "dtype": dtype,
        "drawing": drawing,
        "images_per_call": images,
        "ms_per_call": elapsed / calls * 1e3,
        "images_per_s": calls * images / elapsed,
    }


def bench_vmas(frame_pixels: int, seconds: float, dtype: str) -> dict[str, Any]:
    """VMAS's images/s: frames of `frame_pixels` rendered and cropped per robot in `dtype` for
    `seconds`."""
    reference = VmasCrops(frame_pixels)
    calls, elapsed = timed_calls(lambda: reference.crops(dtype), seconds, min_iters=3)
    return {
        "frame_pixels": list(reference.frame_shape[:2]),
        "dtype": dtype,
        "crop_pixels": 2 * reference.half,
        "frames": calls,
        "ms_per_frame": elapsed / calls * 1e3,
        "images_per_s": calls * N_ROBOTS / elapsed,
    }


def run_bench(
    sizes: tuple[int, ...] = FULL["sizes"], seconds: float = FULL["seconds"], threads: int = 1
) -> dict[str, Any]:
    """swarmgnn's images/s at each B, image dtype and drawing, VMAS's images/s in each dtype at
    both frame sizes, their ratios (same dtype); machine and load recorded."""
    with machine.torch_threads(threads):
        info = machine.machine_info(PACKAGES)
        rows = [bench_size(b, seconds, dtype, drawing) for b in sizes for dtype in IMAGE_DTYPES for drawing in DRAWINGS]
        vmas_rows = [
            bench_vmas(frame, seconds, dtype) for frame in (MATCHED_FRAME, DEFAULT_FRAME) for dtype in IMAGE_DTYPES
        ]
        machine.finish(info)
    reference = {(v["frame_pixels"][0], v["dtype"]): v["images_per_s"] for v in vmas_rows}
    for row in rows:
        row["vs_vmas"] = row["images_per_s"] / reference[MATCHED_FRAME, row["dtype"]]
        row["vs_vmas_default_frame"] = row["images_per_s"] / reference[DEFAULT_FRAME, row["dtype"]]
    return {
        "machine": info,
        "scene": {
            "robots": N_ROBOTS,
            "tasks": N_TASKS,
            "boxes": N_BOXES,
            "robot_radius": ROBOT_RADIUS,
            "task_radius": TASK_RADIUS,
            "box_sides": list(BOX_SIDES),
            "arena": [-ARENA, ARENA],
        },
        "fov": FOV,
        "image_size": SIZE,
        "seconds": seconds,
        "vmas": vmas_rows,
        "rows": rows,
    }


def write(results: dict[str, Any], out: Path, command: str | None = None) -> list[Path]:
    """Write `out` (JSON) and the Markdown table beside it.

    The page shows `command`, by default `swarmgnn bench render --out OUT`.
    """
    return write_results(results, out, markdown, command or f"swarmgnn bench render --out {out}")


def markdown(results: dict[str, Any], files: ResultFiles, command: str) -> str:
    """The page `files.markdown`: the machine, the scene and one row per B against VMAS."""
    s = results["scene"]
    size = results["image_size"]
    matched, default = (str(results["vmas"][0]["frame_pixels"][0]), str(results["vmas"][-1]["frame_pixels"][0]))
    lines = [
        *heading("render", command, files),
        f"Robot-centred RGB images ({size} x {size} x 3, uint8 or float32, {results['fov']:g} world units wide) "
        f"of a scene of {s['robots']} robots, {s['tasks']} tasks (circles) and {s['boxes']} box obstacles "
        f"in [{s['arena'][0]:g}, {s['arena'][1]:g}]^2.",
        machine.describe(results["machine"], PACKAGES),
        "",
        "swarmgnn: one `sensors.robot_crops` call draws the images of all B x N robots of B environments,",
        "by the compiled painter (`compiled`, the CPU default) or the vectorized torch drawing (`torch`, used",
        "on other devices); uint8 is what the task_allocation env observes.",
        'VMAS (reference, same process): `env.render(mode="rgb_array")` of one environment of a VMAS scenario',
        "with the same entities, then per robot a numpy slice of the frame resized to the image size by nearest",
        "pixel, kept uint8 or turned into float32. Two frame sizes: the scale at which a crop is already the",
        "image size (the faster reference; the ratio `vs VMAS`), and VMAS's default 700 x 700 viewer. Each",
        "ratio is against VMAS's images of the same dtype.",
        "",
        "| VMAS frame | crop in the frame | image dtype | ms per frame | images/s |",
        "|---|---|---|---|---|",
        *(
            f"| {v['frame_pixels'][0]} x {v['frame_pixels'][1]} | {v['crop_pixels']} px | {v['dtype']} | "
            f"{v['ms_per_frame']:.2f} | {v['images_per_s']:.0f} |"
            for v in results["vmas"]
        ),
        "",
        f"| B | N | image dtype | drawing | images per call | ms per call | images/s | vs VMAS ({matched} px frame) "
        f"| vs VMAS ({default} px frame) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results["rows"]:
        lines.append(
            f"| {r['num_envs']} | {r['n_robots']} | {r['dtype']} | {r['drawing']} | {r['images_per_call']} "
            f"| {r['ms_per_call']:.2f} | {r['images_per_s']:.0f} | {r['vs_vmas']:.0f}x "
            f"| {r['vs_vmas_default_frame']:.0f}x |"
        )
    lines.append("")
    return "\n".join(lines)
