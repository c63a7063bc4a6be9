"""Off-screen rendering of a replay: an mp4 (real time or slow motion, with a text overlay) and a
side-view still, the reference drawn as a translucent ghost.

Rendering uses ``mujoco.Renderer`` (set ``MUJOCO_GL=egl`` on a machine without a display; Mesa's
software EGL is enough) and by default an "oblique" camera: it follows the biped's centre of mass from
the side of leg and arm 2, like the MJCF's "side" camera, but 30 degrees behind it, so that arm 1 on the
far side is not hidden behind the torso; the trunk is drawn translucent and the far side (leg and arm 1)
a little lighter. The ghost (the reference) is drawn in one translucent colour behind the biped and
slightly grown: a halo where the replay tracks it, a figure of its own where the replay departs from it.
Videos are streamed by mediapy to the ffmpeg binary of the ``imageio-ffmpeg`` wheel, into a temporary
file renamed at the end; the overlay text is drawn with Pillow (matplotlib's dependency) in
matplotlib's DejaVu Sans font.
"""

from __future__ import annotations

import functools
import math
import os
import pathlib

import mujoco
import numpy as np

from armswing_mj.robot.atomic import atomic_path
from armswing_mj.robot.gaitfile import Gait
from armswing_mj.robot.model import load_model
from armswing_mj.robot.phases import Phase

#: The reference's ghost: one colour, translucent, every size grown by GHOST_PAD (m) so that it shows
#: as a halo around a replay that tracks it; GHOST_BEHIND (m): how far behind the biped it is drawn.
GHOST_RGBA = (0.15, 0.85, 0.35, 0.5)
GHOST_PAD = 0.02
GHOST_BEHIND = 1.0
#: The object type the ghost's geoms carry in the mask pass (no geom of the model has it).
_GHOST_MARK = int(mujoco.mjtObj.mjOBJ_SKIN)
#: Opacity of the trunk (so the far arm shows through it) and the blend of the far side (leg and arm 1,
#: behind the torso seen from the side camera) towards white.
TRUNK_ALPHA = 0.4
FAR_SIDE_LIGHTEN = 0.3
#: The default "oblique" camera: (azimuth, elevation) in degrees and distance in m of a free camera
#: looking at the centre of mass; azimuth 90 would be the MJCF's "side" camera, 60 is 30 degrees behind
#: it, so that arm 1, on the far side, shows beside the torso.
OBLIQUE_CAMERA = (60.0, -6.0, 3.0)
#: Video frame rates (frames per second of playback) and slow-motion factors accepted.
FPS_RANGE = (1.0, 120.0)
SLOW_MOTION_RANGE = (0.1, 20.0)
#: The default video frame rate, frames per second.
VIDEO_FPS = 30


def _mediapy():
    import mediapy

    mediapy.set_ffmpeg(_ffmpeg())
    return mediapy


class RenderUnavailable(ValueError):
    """No OpenGL context for off-screen rendering (the backend named by ``MUJOCO_GL`` is missing or broken),
    or no ffmpeg binary to write a video with."""


def _ffmpeg() -> str:
    """The ffmpeg binary videos are written with (the ``imageio-ffmpeg`` wheel's, or ``IMAGEIO_FFMPEG_EXE``),
    or :class:`RenderUnavailable` in one line naming the package and the variable."""
    import imageio_ffmpeg

    try:
        exe = imageio_ffmpeg.get_ffmpeg_exe()
    except RuntimeError:
        exe = None
    if exe is None or not (os.path.isfile(exe) and os.access(exe, os.X_OK)):
        named = os.environ.get("IMAGEIO_FFMPEG_EXE")
        given = f" (IMAGEIO_FFMPEG_EXE={named!r})" if named else ""
        raise RenderUnavailable(
            f"no ffmpeg binary to write videos with{given}: expected the imageio-ffmpeg wheel's "
            "(pip install imageio-ffmpeg) or IMAGEIO_FFMPEG_EXE naming an executable ffmpeg"
        )
    return exe


def _renderer(model: mujoco.MjModel, height: int, width: int) -> mujoco.Renderer:
    """A ``mujoco.Renderer``, or :class:`RenderUnavailable` in one line naming MUJOCO_GL and the packages."""
    try:
        return mujoco.Renderer(model, height=height, width=width)
    except Exception as exc:  # noqa: BLE001 (any backend's failure to make a GL context: one line)
        backend = os.environ.get("MUJOCO_GL", "(unset: a display's)")
        raise RenderUnavailable(
            f"cannot render with MUJOCO_GL={backend} ({type(exc).__name__}: {exc}); "
            "expected egl (off-screen: Debian's libegl1 and libegl-mesa0) or osmesa "
            "(libosmesa6), set before the command"
        ) from None


def check_rendering(*, video: bool = False) -> None:
    """Make (and free) a tiny off-screen context and, with ``video``, find the ffmpeg binary, so that a
    command that will render says at its start, before any work, that it cannot (:class:`RenderUnavailable`)."""
    model = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='1'/></worldbody></mujoco>")
    _renderer(model, 8, 8).close()
    if video:
        _ffmpeg()


class GaitRenderer:
    """Frames of a simulated run (qpos per time), optionally with the reference as a translucent ghost.

    ``see_through``: the trunk translucent and the far side lighter (so both arms show); off, the MJCF's
    own colours."""

    def __init__(
        self, gait: Gait, *, width: int = 640, height: int = 480, camera: str = "oblique", see_through: bool = True
    ):
        if width <= 0 or height <= 0:
            raise ValueError(f"image size must be positive, got {width}x{height}")
        self.model = load_model(gait.arms)
        self.model.vis.global_.offwidth = max(self.model.vis.global_.offwidth, width)
        self.model.vis.global_.offheight = max(self.model.vis.global_.offheight, height)
        self.data = mujoco.MjData(self.model)
        self.ghost = mujoco.MjData(self.model)
        self.renderer = _renderer(self.model, height, width)
        if camera == "oblique":
            self.camera = mujoco.MjvCamera()
            self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
            self.camera.azimuth, self.camera.elevation, self.camera.distance = OBLIQUE_CAMERA
        elif camera in {self.model.camera(c).name for c in range(self.model.ncam)}:
            self.camera = camera
        else:
            raise ValueError(
                f"camera must be 'oblique' or one of the model's cameras "
                f"({', '.join(self.model.camera(c).name for c in range(self.model.ncam))}), got {camera!r}"
            )
        self.see_through = see_through
        self.option = mujoco.MjvOption()
        self.perturb = mujoco.MjvPerturb()
        m = self.model
        self._trunk = m.geom("trunk").id
        self._root = m.body("torso").id
        self._far = {g for g in range(m.ngeom) if m.body(int(m.geom_bodyid[g])).name.endswith("_1")}

    def _restyle(self, scene, first: int, last: int) -> None:
        geom = int(mujoco.mjtObj.mjOBJ_GEOM)
        for i in range(first, last):
            g = scene.geoms[i]
            if g.objtype != geom:
                continue
            if g.objid == self._trunk:
                g.rgba[3] = TRUNK_ALPHA
            elif g.objid in self._far:
                g.rgba[:3] = (1 - FAR_SIDE_LIGHTEN) * g.rgba[:3] + FAR_SIDE_LIGHTEN

    def frame(self, qpos: np.ndarray, ghost_qpos: np.ndarray | None = None) -> np.ndarray:
        """(height, width, 3) uint8 image of configuration ``qpos`` (nq,), with the ghost of ``ghost_qpos``.

        The ghost is composited, not blended in the scene (where it would tint the whole biped): a second,
        segmentation pass draws the biped and the ghost grown by :data:`GHOST_PAD`, moved away from the
        camera along its rays (so its projection is unchanged) to behind the biped, without the floor; the
        pixels the ghost wins there are tinted :data:`GHOST_RGBA` in the image."""
        m, scene = self.model, self.renderer.scene
        self.data.qpos[:] = qpos
        mujoco.mj_forward(m, self.data)
        if isinstance(self.camera, mujoco.MjvCamera):  # follow the centre of mass, in the sagittal plane
            self.camera.lookat[:] = self.data.subtree_com[self._root]
            self.camera.lookat[1] = 0.0
        self.renderer.update_scene(self.data, camera=self.camera)
        if self.see_through:
            self._restyle(scene, 0, scene.ngeom)
        image = self.renderer.render().copy()
        if ghost_qpos is None:
            return image
        self.ghost.qpos[:] = ghost_qpos
        mujoco.mj_forward(m, self.ghost)
        eye = np.mean([scene.camera[0].pos, scene.camera[1].pos], axis=0)
        for i in range(scene.ngeom):  # no floor (static) in the mask pass: only bodies occlude the ghost
            if scene.geoms[i].category != int(mujoco.mjtCatBit.mjCAT_DYNAMIC):
                scene.geoms[i].pos[2] -= 1e4
        first = scene.ngeom
        mujoco.mjv_addGeoms(m, self.ghost, self.option, self.perturb, mujoco.mjtCatBit.mjCAT_DYNAMIC, scene)
        for i in range(first, scene.ngeom):
            g = scene.geoms[i]
            depth = float(np.linalg.norm(g.pos - eye))
            scale = (depth + GHOST_BEHIND) / max(depth, 1e-6)
            g.pos[:] = eye + scale * (g.pos - eye)
            g.size[:] = scale * (g.size + GHOST_PAD)
            g.objtype = _GHOST_MARK
        self.renderer.enable_segmentation_rendering()
        try:
            mask = self.renderer.render()[..., 1] == _GHOST_MARK
        finally:
            self.renderer.disable_segmentation_rendering()
        alpha, colour = GHOST_RGBA[3], 255 * np.array(GHOST_RGBA[:3])
        image[mask] = ((1 - alpha) * image[mask] + alpha * colour).astype(np.uint8)
        return image

    def close(self) -> None:
        self.renderer.close()


def frame_times(duration: float, fps: float) -> np.ndarray:
    """Frame instants for a video of ``duration`` s at ``fps`` frames per second."""
    return np.arange(int(np.floor(duration * fps + 1e-9)) + 1) / fps


def _number_in(name: str, value, low: float, high: float) -> float:
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float, np.integer, np.floating))
        or not math.isfinite(value)
        or not low <= value <= high
    ):
        raise ValueError(f"{name} must be a number in [{low:g}, {high:g}], got {value!r}")
    return float(value)


def overlay_text(gait: Gait, t: float, *, steps: int | None = None, slow_motion: float = 1.0) -> str:
    """The overlay of a video frame at simulated time ``t`` s: mode, speed and k of the gait; time, step
    (counted from 1, of ``steps`` if given) and phase; the slow-motion factor when it is not 1."""
    step = int(np.floor(t / gait.step_time + 1e-9))
    if steps:  # the end of the last step (t = steps T, the video's last frame) is still that step
        step = min(step, steps - 1)
    phase = (Phase.DOUBLE if t - step * gait.step_time < gait.ds_time else Phase.SINGLE).short.upper()
    of = f"/{steps}" if steps else ""
    slow = f"   x{1 / slow_motion:.3g} speed" if slow_motion != 1 else ""
    return (
        f"{gait.mode} arms   V = {gait.speed:g} m/s   k = {gait.stiffness:g} N m/rad\n"
        f"t = {t:6.3f} s   step {step + 1}{of}   {phase}{slow}"
    )


@functools.lru_cache(maxsize=8)
def _font(size: int):
    from PIL import ImageFont

    try:
        from matplotlib import font_manager

        return ImageFont.truetype(font_manager.findfont("DejaVu Sans"), size)
    except (ImportError, OSError):
        return ImageFont.load_default(size)


def draw_overlay(image: np.ndarray, text: str, *, origin: tuple[int, int] = (6, 6)) -> tuple[np.ndarray, tuple]:
    """(image with ``text`` in white on a darkened box at ``origin`` (x, y) px, box (x0, y0, x1, y1) px):
    pixels outside the box are those of ``image``."""
    from PIL import Image, ImageDraw

    h, w = image.shape[:2]
    font = _font(max(9, round(h / 36)))
    draw = ImageDraw.Draw(Image.new("RGB", (1, 1)))
    left, top, right, bottom = draw.multiline_textbbox((0, 0), text, font=font, spacing=3)
    pad = max(3, font.size // 3)
    x0, y0 = origin
    x1, y1 = min(w, x0 + right - left + 2 * pad), min(h, y0 + bottom - top + 2 * pad)
    out = image.copy()
    region = out[y0:y1, x0:x1].astype(float)
    out[y0:y1, x0:x1] = (0.4 * region).astype(np.uint8)
    pil = Image.fromarray(out[y0:y1, x0:x1])
    ImageDraw.Draw(pil).multiline_text((pad - left, pad - top), text, font=font, fill=(255, 255, 255), spacing=3)
    out[y0:y1, x0:x1] = np.asarray(pil)
    return out, (x0, y0, x1, y1)


def write_video(
    path: str | os.PathLike,
    gait: Gait,
    time: np.ndarray,
    qpos: np.ndarray,
    ghost: np.ndarray | None = None,
    *,
    fps: float = VIDEO_FPS,
    slow_motion: float = 1.0,
    width: int = 640,
    height: int = 480,
    overlay: bool = True,
) -> pathlib.Path:
    """Render the run (time (M,), qpos (M, nq); ghost (M, nq) or None) to an mp4 played at ``fps`` frames
    per second (in [1, 120]); ``slow_motion`` s of playback per simulated second (2: half speed, in
    [0.1, 20]), so a run of D s gives D fps slow_motion + 1 frames; ``overlay``: mode, speed, k, time,
    step and phase written on every frame (:func:`overlay_text`)."""
    path = pathlib.Path(path)
    if path.suffix.lower() != ".mp4":
        raise ValueError(f"video file must end in .mp4, got {str(path)!r}")
    fps = _number_in("fps", fps, *FPS_RANGE)
    slow_motion = _number_in("slow_motion", slow_motion, *SLOW_MOTION_RANGE)
    time = np.asarray(time, float)
    sim_times = frame_times(time[-1], fps * slow_motion)  # simulated instants, 1 / (fps slow_motion) apart
    idx = np.clip(np.searchsorted(time, sim_times), 0, len(time) - 1)
    steps = max(1, int(np.ceil(time[-1] / gait.step_time - 1e-3)))  # a run of n steps ends within dt of n T
    media = _mediapy()
    rend = GaitRenderer(gait, width=width, height=height)
    try:
        with atomic_path(path) as tmp, media.VideoWriter(tmp, shape=(height, width), fps=fps) as writer:
            for t, i in zip(sim_times, idx):
                image = rend.frame(qpos[i], None if ghost is None else ghost[i])
                if overlay:
                    image = draw_overlay(image, overlay_text(gait, float(t), steps=steps, slow_motion=slow_motion))[0]
                writer.add_image(image)
    finally:
        rend.close()
    return path


def write_still(
    path: str | os.PathLike,
    gait: Gait,
    qpos: np.ndarray,
    ghost: np.ndarray | None = None,
    *,
    width: int = 640,
    height: int = 480,
) -> pathlib.Path:
    """One side-view PNG of configuration qpos (nq,), the ghost (nq,) the reference at the same instant."""
    path = pathlib.Path(path)
    rend = GaitRenderer(gait, width=width, height=height)
    try:
        image = rend.frame(qpos, ghost)
    finally:
        rend.close()
    with atomic_path(path) as tmp:
        _mediapy().write_image(tmp, image)
    return path


def readme_image(gait: Gait, run=None, *, width: int = 560, height: int = 640) -> np.ndarray:
    """A frame for the README picture: the replay ``run`` (:class:`armswing_mj.walk.simulate.Run`, or the
    gait's own samples when None) near the end of its third step, arms wide, the reference as the ghost;
    cropped to the biped's height."""
    if run is not None:
        k = min(2, max(0, int(run.time[-1] / gait.step_time) - 1))
        i = min(int(np.searchsorted(run.time, (k + 1) * gait.step_time - 0.03)), len(run.time) - 1)
        qpos, ghost = run.qpos[i], run.qpos_ref[i]
    else:
        qpos, ghost = gait.qpos[-1], None
    rend = GaitRenderer(gait, width=width, height=height)
    try:
        image = rend.frame(qpos, ghost)
    finally:
        rend.close()
    return image[int(0.12 * height) : int(0.9 * height)]


def write_readme_figure(path: str | os.PathLike, gait: Gait, run=None) -> pathlib.Path:
    """The README's picture (:func:`armswing_mj.viz.plots.plot_readme`): a frame of the replay ``run``
    (:func:`readme_image`) beside the stick strip of one step of ``gait``."""
    from armswing_mj.viz.sticks import plot_readme

    return plot_readme(path, gait, readme_image(gait, run))
