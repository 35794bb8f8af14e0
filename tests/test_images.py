"""The batched rasterizer (`swarmgnn.sensors`): crops centred on their robots, exact pixel sets of
circles and boxes, identity with a per-pixel Python reference, visibility, drawing order, shapes,
dtypes and passes; the compiled and the torch drawing give the same images."""

from __future__ import annotations

import pytest
import torch

from swarmgnn.core.errors import ConfigError
from swarmgnn.sensors import Boxes, Circles, Scene, raster, render_scene, robot_crops

RED, GREEN, BLUE, GREY = (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0), (0.5, 0.5, 0.5)
WHITE = (1.0, 1.0, 1.0)
DRAWINGS = ("compiled", "torch")


def _pixels_of(image: torch.Tensor, colour: tuple[float, float, float]) -> set[tuple[int, int]]:
    """The (row, col) pixels of `image` [3, H, W] that show `colour`."""
    hit = (image == torch.tensor(colour, dtype=image.dtype)[:, None, None]).all(dim=0)
    return {(int(i), int(j)) for i, j in hit.nonzero().tolist()}


def _inside(layer: Circles | Boxes, b: int, k: int, x: float, y: float) -> bool:
    """The pixel test of one shape, in Python floats, in the order the module docstring states."""
    cx, cy = layer.centre[b, k].tolist()
    dx, dy = x - cx, y - cy
    if isinstance(layer, Circles):
        r = float(layer.radius[b, k])
        return dy * dy + dx * dx <= r * r
    hx, hy = layer.half_size[b, k].tolist()
    return abs(dx) <= hx and abs(dy) <= hy


def _reference_view(scene: Scene, b: int, x0: float, y1: float, sx: float, sy: float, h: int, w: int):
    """[3, h, w]: environment b with its top-left corner at (x0, y1), pixels sx by sy, drawn pixel
    by pixel and shape by shape in drawing order."""
    image = torch.empty(3, h, w)
    for i in range(h):
        y = y1 - (i + 0.5) * sy
        for j in range(w):
            x = x0 + (j + 0.5) * sx
            colour = scene.background
            for layer in scene.layers:
                for k in range(layer.centre.shape[1]):
                    if bool(layer.visible[b, k]) and _inside(layer, b, k, x, y):
                        colour = tuple(layer.colour[b, k].tolist())
            image[:, i, j] = torch.tensor(colour)
    return image


def reference_crops(scene: Scene, centres: torch.Tensor, fov: float, size: int) -> torch.Tensor:
    b, n, _ = centres.shape
    out = torch.empty(b, n, 3, size, size)
    for e in range(b):
        for r in range(n):
            cx, cy = centres[e, r].tolist()
            out[e, r] = _reference_view(scene, e, cx - fov / 2, cy + fov / 2, fov / size, fov / size, size, size)
    return out


def random_scene(
    b: int, gen: torch.Generator, dtype: torch.dtype = torch.float64, dyadic: bool = False, robots: int = 3
) -> tuple[Scene, torch.Tensor]:
    """Boxes, then circle tasks, then circle robots (some of each invisible), each shape its own
    colour; `dyadic`: every coordinate a multiple of 1/16, so float32 computes them exactly and
    many pixel centres lie exactly on shape boundaries."""

    def coords(*shape: int, low: float, high: float) -> torch.Tensor:
        if dyadic:
            return torch.randint(int(low * 16), int(high * 16) + 1, shape, generator=gen).to(dtype) / 16
        return (torch.rand(shape, generator=gen, dtype=torch.float64) * (high - low) + low).to(dtype)

    def colours(k: int) -> torch.Tensor:
        return torch.rand(b, k, 3, generator=gen)

    def visible(k: int) -> torch.Tensor:
        return torch.rand(b, k, generator=gen) < 0.8

    boxes = Boxes(coords(b, 4, 2, low=-1, high=1), coords(b, 4, 2, low=0, high=0.4), colours(4), visible(4))
    tasks = Circles(coords(b, 5, 2, low=-1, high=1), coords(b, 5, low=0, high=0.3), colours(5), visible(5))
    pos = coords(b, robots, 2, low=-1, high=1)
    bots = Circles(pos, coords(b, robots, low=0.05, high=0.2), colours(robots), visible(robots))
    return Scene((boxes, tasks, bots), background=(0.9, 0.8, 0.7)), pos


def test_crop_is_centred_on_its_robot_and_draws_exact_pixel_sets():
    # fov 2 over 16 pixels: pixel centres at offsets -0.9375 + 0.125 j (x) and 0.9375 - 0.125 i (y)
    # from the robot, all exact in float32.
    robot = torch.tensor([[[0.5, -0.25]]])
    # A circle centred on pixel (3, 10): offset (0.3125, 0.5625); radius 0.15 takes the pixel and
    # its 4 neighbours (0.125 away), not the diagonal ones (0.177 away).
    task = Circles.of(robot + torch.tensor([0.3125, 0.5625]), 0.15, GREEN)
    # A box at offset (-0.5, -0.5), half size (0.2, 0.07): columns 2..5, rows 11 and 12.
    box = Boxes.of(robot + torch.tensor([-0.5, -0.5]), (0.2, 0.07), GREY)
    # The robot (radius 0.1) takes the 4 pixels around the crop's centre (0.088 away).
    scene = Scene((box, task, Circles.of(robot, 0.1, BLUE)))
    image = robot_crops(scene, robot, fov=2.0, size=16)[0, 0]
    assert _pixels_of(image, GREEN) == {(3, 10), (2, 10), (4, 10), (3, 9), (3, 11)}
    assert _pixels_of(image, GREY) == {(i, j) for i in (11, 12) for j in range(2, 6)}
    assert _pixels_of(image, BLUE) == {(7, 7), (7, 8), (8, 7), (8, 8)}
    assert len(_pixels_of(image, WHITE)) == 16 * 16 - 5 - 8 - 4


def test_crops_follow_each_robot_in_each_environment():
    # Two environments, two robots each; one small box per environment just above-left of robot 1.
    pos = torch.tensor([[[0.0, 0.0], [3.0, 1.0]], [[-2.0, 5.0], [1.0, -4.0]]])
    boxes = Boxes.of(pos[:, 1:] + torch.tensor([-0.3125, 0.3125]), (0.05, 0.05), RED)
    scene = Scene((boxes,))
    crops = robot_crops(scene, pos, fov=1.0, size=8)  # pixel centres at offsets -0.4375 + 0.125 j
    for b in range(2):
        assert _pixels_of(crops[b, 1], RED) == {(1, 1)}
        assert _pixels_of(crops[b, 0], RED) == set()


@pytest.mark.parametrize("backend", DRAWINGS)
@pytest.mark.parametrize("dyadic,dtype", [(False, torch.float64), (True, torch.float32), (True, torch.float64)])
def test_crops_equal_the_per_pixel_reference(dyadic, dtype, backend):
    gen = torch.Generator().manual_seed(3)
    for fov, size in ((1.0, 16), (0.75, 9), (2.5, 12)):
        scene, pos = random_scene(3, gen, dtype, dyadic)
        ours = robot_crops(scene, pos, fov, size, backend=backend)
        assert torch.equal(ours, reference_crops(scene, pos, fov, size))


@pytest.mark.parametrize("backend", DRAWINGS)
def test_full_view_equals_the_reference_and_a_crop_of_the_same_window(backend):
    gen = torch.Generator().manual_seed(4)
    scene, pos = random_scene(2, gen, torch.float32, dyadic=True)
    extent = (-1.25, 1.0, -0.5, 1.25)  # 2.25 wide, 1.75 high
    view = render_scene(scene, (14, 18), extent, backend=backend)
    assert view.shape == (2, 3, 14, 18)
    for b in range(2):
        assert torch.equal(view[b], _reference_view(scene, b, -1.25, 1.25, 2.25 / 18, 1.75 / 14, 14, 18))
    window = render_scene(scene, 16, (-1.0, 1.0, -0.5, 1.5), backend=backend)
    crop = robot_crops(scene, torch.tensor([0.0, 0.5]).expand(2, 1, 2), 2.0, 16, backend=backend)
    assert torch.equal(window, crop[:, 0])


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_compiled_and_torch_drawing_give_the_same_images(dtype):
    # Non-dyadic float32 coordinates round in both paths; shapes that leave the view, a shape
    # with a NaN centre and one very far away are drawn (or not) alike.
    gen = torch.Generator().manual_seed(7)
    for b, n, fov, size in ((6, 4, 0.5, 64), (3, 2, 3.0, 33), (2, 5, 0.05, 8), (4, 1, 1.0, 1)):
        scene, pos = random_scene(b, gen, dtype, robots=n)
        boxes = scene.layers[0]
        centre = boxes.centre.clone()
        centre[0, 0] = float("nan")
        centre[-1, 1] = 1e30
        scene = Scene(
            (Boxes(centre, boxes.half_size, boxes.colour, boxes.visible), *scene.layers[1:]), scene.background
        )
        for out in (torch.float32, torch.uint8):
            compiled = robot_crops(scene, pos, fov, size, dtype=out, backend="compiled")
            assert torch.equal(compiled, robot_crops(scene, pos, fov, size, dtype=out, backend="torch"))
        extent = (-1.1, 0.9, -0.7, 1.3)
        assert torch.equal(
            render_scene(scene, (size, 2 * size), extent),
            render_scene(scene, (size, 2 * size), extent, backend="torch"),
        )


def test_auto_draws_compiled_on_the_cpu(monkeypatch):
    scene, pos = random_scene(2, torch.Generator().manual_seed(8), torch.float32)

    def not_this_path(*args, **kwargs):
        raise AssertionError("the torch drawing ran")

    monkeypatch.setattr(raster, "_draw_vectorized", not_this_path)
    assert robot_crops(scene, pos, 0.5, 8).shape == (2, 3, 3, 8, 8)
    with pytest.raises(AssertionError, match="torch drawing"):
        robot_crops(scene, pos, 0.5, 8, backend="torch")


def test_full_view_rows_go_down_in_world_y():
    box = Boxes.of(torch.tensor([[[-0.9, 0.9]]]), (0.1, 0.2), RED)  # the top-left corner
    view = render_scene(Scene((box,)), (4, 8), (-1.0, 1.0, -1.0, 1.0))[0]
    assert _pixels_of(view, RED) == {(0, 0)}


def test_invisible_shapes_are_not_drawn():
    pos = torch.zeros(2, 1, 2)
    visible = torch.tensor([[True, False], [False, False]])
    tasks = Circles.of(torch.tensor([[0.0, 0.0], [0.0, 0.0]]).expand(2, 2, 2), 0.3, (GREEN, RED), visible)
    hidden_box = Boxes.of(torch.zeros(2, 1, 2), (0.2, 0.2), GREY, torch.zeros(2, 1, dtype=torch.bool))
    crops = robot_crops(Scene((hidden_box, tasks)), pos, fov=1.0, size=10)
    assert _pixels_of(crops[0, 0], GREEN) and not _pixels_of(crops[0, 0], RED)
    assert len(_pixels_of(crops[1, 0], WHITE)) == 100  # nothing drawn at all
    assert not _pixels_of(crops[0, 0], GREY)


def test_later_layers_and_shapes_are_drawn_over_earlier_ones():
    pos = torch.zeros(1, 1, 2)
    obstacle = Boxes.of(torch.zeros(1, 1, 2), (0.4, 0.4), GREY)
    task = Circles.of(torch.zeros(1, 1, 2), 0.25, GREEN)
    robot = Circles.of(pos, 0.1, BLUE)
    image = robot_crops(Scene((obstacle, task, robot)), pos, fov=1.0, size=20)[0, 0]
    centre = (10, 10)  # offset (0.025, -0.025): inside all three
    edge = (10, 15)  # offset (0.275, -0.025): the obstacle only
    ring = (10, 13)  # offset (0.175, -0.025): the task and the obstacle
    assert image[:, centre[0], centre[1]].tolist() == list(BLUE)
    assert image[:, ring[0], ring[1]].tolist() == list(GREEN)
    assert image[:, edge[0], edge[1]].tolist() == list(GREY)
    # Drawn the other way round, the obstacle covers both.
    flipped = robot_crops(Scene((robot, task, obstacle)), pos, fov=1.0, size=20)[0, 0]
    assert _pixels_of(flipped, GREY) == _pixels_of(image, GREY) | _pixels_of(image, GREEN) | _pixels_of(image, BLUE)
    # Within a layer the shape of the larger index is on top.
    two = Circles.of(torch.tensor([[[0.0, 0.0], [0.1, 0.0]]]), 0.2, (RED, GREEN))
    image = robot_crops(Scene((two,)), pos, fov=1.0, size=20)[0, 0]
    assert image[:, 10, 11].tolist() == list(GREEN)  # offset (0.075, -0.025): inside both


@pytest.mark.parametrize("b,n,size", [(1, 1, 1), (2, 3, 7), (5, 2, 32), (4, 6, 64)])
@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_shapes_dtype_range_and_passes_give_the_same_images(b, n, size, dtype):
    gen = torch.Generator().manual_seed(b * 100 + n * 10 + size)
    scene, pos = random_scene(b, gen, dtype, robots=n)
    crops = robot_crops(scene, pos, fov=0.8, size=size)
    assert crops.shape == (b, n, 3, size, size) and crops.dtype == torch.float32
    assert crops.min() >= 0 and crops.max() <= 1
    for max_elements in (1, size * size * 3, 50_000):
        torch_drawn = robot_crops(scene, pos, fov=0.8, size=size, max_elements=max_elements, backend="torch")
        assert torch.equal(torch_drawn, crops)
    # uint8 crops are the float crops' colours rounded to 0..255.
    as_bytes = robot_crops(scene, pos, fov=0.8, size=size, dtype=torch.uint8)
    assert as_bytes.dtype == torch.uint8 and torch.equal(as_bytes, (crops * 255).round().to(torch.uint8))
    view = render_scene(scene, size, (-1.0, 1.0, -1.0, 1.0))
    assert view.shape == (b, 3, size, size) and view.dtype == torch.float32
    assert torch.equal(render_scene(scene, size, (-1.0, 1.0, -1.0, 1.0), max_elements=1, backend="torch"), view)


def test_empty_layers_and_no_robots():
    empty = Circles.of(torch.zeros(3, 0, 2), 0.1, RED)
    crops = robot_crops(Scene((empty,), background=GREY), torch.zeros(3, 2, 2), 1.0, 4)
    assert torch.equal(crops, torch.tensor(GREY)[:, None, None].expand(3, 2, 3, 4, 4))
    assert robot_crops(Scene((empty,)), torch.zeros(3, 0, 2), 1.0, 4).shape == (3, 0, 3, 4, 4)


def test_bad_input_is_a_config_error():
    pos = torch.zeros(2, 1, 2)
    scene = Scene((Circles.of(pos, 0.1, RED),))
    for call, field in (
        (lambda: robot_crops(scene, torch.zeros(3, 1, 2), 1.0), "centres"),
        (lambda: robot_crops(scene, pos, 0.0), "fov"),
        (lambda: robot_crops(scene, pos, 1.0, 0), "size"),
        (lambda: robot_crops(scene, pos, 1.0, max_elements=0), "max_elements"),
        (lambda: robot_crops(scene, pos, 1.0, dtype=torch.int32), "dtype"),
        (lambda: robot_crops(scene, pos, 1.0, backend="numba"), "backend"),
        (lambda: robot_crops(Scene((Circles.of(pos.half(), 0.1, RED),)), pos, 1.0, backend="compiled"), "backend"),
        (lambda: render_scene(scene, 8, (1.0, 0.0, 0.0, 1.0)), "extent"),
        (lambda: Circles(pos, torch.ones(2, 2), torch.ones(2, 1, 3), torch.ones(2, 1, dtype=torch.bool)), "radius"),
        (lambda: Boxes.of(pos, (0.1, 0.1), RED, torch.ones(2, 1)), "visible"),
        (lambda: Scene((Circles.of(pos, 0.1, RED), Circles.of(torch.zeros(3, 1, 2), 0.1, RED))), "layers"),
    ):
        with pytest.raises(ConfigError, match=field):
            call()
