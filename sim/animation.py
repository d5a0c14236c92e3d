"""An animation of the UR5 drawing the F: the desired path and the traced path in the scene.

Rendered offscreen on the CPU (``MUJOCO_GL=osmesa``, set by :mod:`sim` unless already set;
Debian's ``libosmesa6``), from a recorded closed-loop trace, as a GIF of a few seconds.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
from PIL import Image

from .closed_loop import Trace
from .plant import build_spec

__all__ = ["animate_f"]

AZ_DIST = (1.1, 180.0, -65.0)  # camera distance [m], azimuth and elevation [deg]
LOG_EVERY = 10  # frames between two progress lines of animate_f


def _segment(scene, a, b, rgba, width):
    if scene.ngeom >= scene.maxgeom:
        return
    geom = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(
        geom, mujoco.mjtGeom.mjGEOM_CAPSULE, np.zeros(3), np.zeros(3), np.zeros(9), np.asarray(rgba, dtype=np.float32)
    )
    mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_CAPSULE, width, np.asarray(a, float), np.asarray(b, float))
    scene.ngeom += 1


def animate_f(
    setup,
    trace: Trace,
    path: str | Path,
    width: int = 400,
    height: int = 300,
    frames: int = 100,
    fps: int = 12,
    log=None,
) -> Path:
    """Write a GIF of ``trace`` (scenario F) to ``path``: ``frames`` frames at ``fps``.

    ``log(line)``, if given, hears the progress every :data:`LOG_EVERY` frames (a few seconds on the CPU).
    """
    spec = build_spec(setup.robot)
    floor = spec.worldbody.add_geom()
    floor.type = mujoco.mjtGeom.mjGEOM_PLANE
    floor.size = [1.5, 1.5, 0.05]
    floor.rgba = [0.85, 0.87, 0.9, 1.0]
    light = spec.worldbody.add_light()
    light.pos = [0.5, 0.0, 2.5]
    light.dir = [0.0, 0.0, -1.0]
    model = spec.compile()
    data = mujoco.MjData(model)
    desired = np.array([setup.scenario_f.at(t)[:3, 3] for t in np.linspace(0, setup.scenario_f.duration, 200)])
    traced = trace.T[:, :3, 3]
    camera = mujoco.MjvCamera()
    camera.lookat[:] = desired.mean(axis=0) + [-0.2, 0.0, -0.1]
    camera.distance, camera.azimuth, camera.elevation = AZ_DIST
    picks = np.linspace(0, len(trace.t) - 1, frames).round().astype(int)
    images = []
    renderer = mujoco.Renderer(model, height, width, max_geom=2000)
    try:
        for k in picks:
            data.qpos[:] = trace.q[k]
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera)
            for a, b in zip(desired[:-1], desired[1:], strict=True):
                _segment(renderer.scene, a, b, (0.1, 0.5, 1.0, 1.0), 0.006)
            for a, b in zip(traced[:k][:-1:2], traced[1 : k + 1 : 2], strict=False):
                _segment(renderer.scene, a, b, (1.0, 0.15, 0.1, 1.0), 0.009)
            images.append(Image.fromarray(renderer.render()))
            if log is not None and len(images) % LOG_EVERY == 0:
                log(f"animation: {len(images)} of {frames} frames rendered")
    finally:
        renderer.close()
    path = Path(path)
    palette = images[len(images) // 2].quantize(colors=64)
    frames_p = [im.quantize(palette=palette) for im in images]
    frames_p[0].save(path, save_all=True, append_images=frames_p[1:], duration=int(1000 / fps), loop=0, optimize=True)
    return path
