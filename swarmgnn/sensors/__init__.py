"""Simulated sensors from entity positions, batched: robot-centred RGB images of a scene of
circles and boxes (a torch rasterizer), for image observations and videos."""

from swarmgnn.sensors.raster import MAX_ELEMENTS, render_scene, robot_crops
from swarmgnn.sensors.scene import Boxes, Circles, Scene

__all__ = ["MAX_ELEMENTS", "Boxes", "Circles", "Scene", "render_scene", "robot_crops"]
