"""Rendered filmstrips of rollouts (the paper's Fig. 7): per command, the robot's pose at the last
selected time drawn opaque over progressively more transparent earlier poses, from a fixed camera, with
the command and the measured mean velocity written under it.

Rendering uses MuJoCo's native renderer on the scene model (``MUJOCO_GL=egl`` for headless machines),
from recorded ``qpos`` trajectories (MJX or native rollouts alike). No JAX here.
"""

from __future__ import annotations

import mujoco
import numpy as np

from omnimimic_jax.core import robot

PANEL_SIZE = (360, 480)  # height, width (pixels)
POSE_TIMES_S = (0.4, 0.8, 1.2, 1.6, 2.0, 2.4, 2.8)  # the last one opaque (the paper's 2.8 s pose)
OLDEST_ALPHA, NEWEST_ALPHA = 0.15, 0.6  # opacity of the earliest and the latest ghost pose


def qualitative_success(command, mean_velocity, fraction: float = 0.5) -> bool:
    """A combined command is executed when every component of the mean body-frame velocity has the
    command's sign and at least ``fraction`` of its magnitude (command, mean_velocity: [3])."""
    c, v = np.asarray(command, float), np.asarray(mean_velocity, float)
    return bool(np.all(np.sign(v) == np.sign(c)) and np.all(np.abs(v) >= fraction * np.abs(c)))


class FilmstripRenderer:
    """Renders pose sequences of the Go2 scene; keep one per process (it holds a GL context)."""

    def __init__(self, size: tuple[int, int] = PANEL_SIZE):
        self.model = mujoco.MjModel.from_xml_path(str(robot.SCENE_XML))
        self.data = mujoco.MjData(self.model)
        self.height, self.width = size
        self.renderer = mujoco.Renderer(self.model, self.height, self.width)
        # Geoms of the robot: every geom not on the world body (the floor is).
        self.robot_geoms = np.flatnonzero(self.model.geom_bodyid != 0)

    def close(self) -> None:
        self.renderer.close()

    def _camera(self, positions: np.ndarray) -> mujoco.MjvCamera:
        """A fixed camera looking at the middle of the base positions [K, 3], far enough for all."""
        camera = mujoco.MjvCamera()
        camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        lo, hi = positions.min(0), positions.max(0)
        camera.lookat[:] = [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, 0.25]
        camera.distance = 1.6 + 0.9 * float(np.linalg.norm(hi[:2] - lo[:2]))
        camera.elevation, camera.azimuth = -35.0, 135.0
        return camera

    def _render_pose(self, qpos: np.ndarray, camera) -> tuple[np.ndarray, np.ndarray]:
        """(rgb [H, W, 3] uint8, robot mask [H, W] bool) of one pose."""
        self.data.qpos[:] = qpos
        self.data.qvel[:] = 0.0
        mujoco.mj_forward(self.model, self.data)
        self.renderer.update_scene(self.data, camera)
        rgb = self.renderer.render().copy()
        self.renderer.enable_segmentation_rendering()
        self.renderer.update_scene(self.data, camera)
        seg = self.renderer.render()
        self.renderer.disable_segmentation_rendering()
        is_geom = seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM)
        mask = is_geom & np.isin(seg[..., 0], self.robot_geoms)
        return rgb, mask

    def panel(self, qpos: np.ndarray, control_dt: float, times_s=POSE_TIMES_S) -> np.ndarray:
        """One panel [H, W, 3] uint8 from a trajectory ``qpos`` [T, 19] (step t at time (t + 1) dt): the
        pose at the last of ``times_s`` opaque, earlier ones blended in with rising opacity."""
        steps = [min(len(qpos) - 1, max(0, round(t / control_dt) - 1)) for t in times_s]
        camera = self._camera(qpos[steps, :3])
        image, last_mask = self._render_pose(qpos[steps[-1]], camera)
        image = image.astype(np.float64)
        ghosts = steps[:-1]
        for k, step in enumerate(ghosts):  # oldest first, so newer ghosts cover older ones
            alpha = OLDEST_ALPHA + (NEWEST_ALPHA - OLDEST_ALPHA) * k / max(len(ghosts) - 1, 1)
            rgb, mask = self._render_pose(qpos[step], camera)
            sel = mask & ~last_mask
            image[sel] = (1 - alpha) * image[sel] + alpha * rgb[sel]
        return image.round().astype(np.uint8)


def filmstrip_sheet(panels: list[np.ndarray], captions: list[str], columns: int = 4):
    """Panels (each [H, W, 3]) in a grid with a caption line under each: a PIL image."""
    from PIL import Image, ImageDraw

    h, w = panels[0].shape[:2]
    caption_h = 40
    rows = -(-len(panels) // columns)
    sheet = Image.new("RGB", (columns * w, rows * (h + caption_h)), "white")
    draw = ImageDraw.Draw(sheet)
    for i, (panel, text) in enumerate(zip(panels, captions, strict=True)):
        x, y = (i % columns) * w, (i // columns) * (h + caption_h)
        sheet.paste(Image.fromarray(panel), (x, y))
        draw.multiline_text((x + 6, y + h + 3), text, fill="black", spacing=2)
    return sheet
