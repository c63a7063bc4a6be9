"""Off-screen rendering of a replay: mp4 at real time, a side-view still, with the reference as a ghost.

Rendering uses ``mujoco.Renderer`` (set ``MUJOCO_GL=egl`` on a machine without a
display; Mesa's software EGL is enough) and the "side" camera, which follows
the biped's centre of mass. Videos are written by mediapy with the ffmpeg
binary of the ``imageio-ffmpeg`` wheel, to a temporary file renamed at the end.
"""

from __future__ import annotations

import os
import pathlib

import mujoco
import numpy as np

from armswing_mj.robot.atomic import atomic_path
from armswing_mj.robot.gaitfile import Gait
from armswing_mj.robot.model import load_model

GHOST_ALPHA = 0.25


def _mediapy():
    import imageio_ffmpeg
    import mediapy

    mediapy.set_ffmpeg(imageio_ffmpeg.get_ffmpeg_exe())
    return mediapy


class GaitRenderer:
    """Frames of a simulated run (qpos per time), optionally with the reference as a translucent ghost."""

    def __init__(self, gait: Gait, *, width: int = 640, height: int = 480, camera: str = "side"):
        if width <= 0 or height <= 0:
            raise ValueError(f"image size must be positive, got {width}x{height}")
        self.model = load_model(gait.arms)
        self.model.vis.global_.offwidth = max(self.model.vis.global_.offwidth, width)
        self.model.vis.global_.offheight = max(self.model.vis.global_.offheight, height)
        self.data = mujoco.MjData(self.model)
        self.ghost = mujoco.MjData(self.model)
        self.renderer = mujoco.Renderer(self.model, height=height, width=width)
        self.camera = camera
        self.option = mujoco.MjvOption()
        self.perturb = mujoco.MjvPerturb()

    def frame(self, qpos: np.ndarray, ghost_qpos: np.ndarray | None = None) -> np.ndarray:
        """(height, width, 3) uint8 image of configuration ``qpos`` (nq,)."""
        self.data.qpos[:] = qpos
        mujoco.mj_forward(self.model, self.data)
        self.renderer.update_scene(self.data, camera=self.camera)
        if ghost_qpos is not None:
            self.ghost.qpos[:] = ghost_qpos
            mujoco.mj_forward(self.model, self.ghost)
            scene = self.renderer.scene
            first = scene.ngeom
            mujoco.mjv_addGeoms(self.model, self.ghost, self.option, self.perturb,
                                mujoco.mjtCatBit.mjCAT_DYNAMIC, scene)
            for i in range(first, scene.ngeom):
                scene.geoms[i].rgba[3] = GHOST_ALPHA
        return self.renderer.render().copy()

    def close(self) -> None:
        self.renderer.close()


def frame_times(duration: float, fps: float) -> np.ndarray:
    """Frame instants for a video of ``duration`` s at ``fps`` frames per second."""
    return np.arange(int(np.floor(duration * fps)) + 1) / fps


def write_video(path: str | os.PathLike, gait: Gait, time: np.ndarray, qpos: np.ndarray,
                ghost: np.ndarray | None = None, *, fps: int = 30, width: int = 640, height: int = 480) -> pathlib.Path:
    """Render the run (time (M,), qpos (M, nq); ghost (M, nq) or None) at real time to an mp4."""
    path = pathlib.Path(path)
    if path.suffix.lower() != ".mp4":
        raise ValueError(f"video file must end in .mp4, got {str(path)!r}")
    rend = GaitRenderer(gait, width=width, height=height)
    try:
        idx = np.clip(np.searchsorted(time, frame_times(time[-1], fps)), 0, len(time) - 1)
        frames = [rend.frame(qpos[i], None if ghost is None else ghost[i]) for i in idx]
    finally:
        rend.close()
    media = _mediapy()
    with atomic_path(path) as tmp:
        media.write_video(tmp, frames, fps=fps)
    return path


def write_still(path: str | os.PathLike, gait: Gait, qpos: np.ndarray, ghost: np.ndarray | None = None, *,
                width: int = 640, height: int = 480) -> pathlib.Path:
    """One side-view PNG of configuration qpos (nq,)."""
    path = pathlib.Path(path)
    rend = GaitRenderer(gait, width=width, height=height)
    try:
        image = rend.frame(qpos, ghost)
    finally:
        rend.close()
    with atomic_path(path) as tmp:
        _mediapy().write_image(tmp, image)
    return path
