"""A GIF of a run on :class:`~omniadapt.plants.mujoco.MujocoPlant`, rendered by MuJoCo offscreen.

The GIF replays what the run recorded: the planar pose [x, y, theta] of P at the output times, with the base at
its resting height and each wheel turned by the rolling of (8) (r phi_i = integral of (H xi_dot)_i). Tilt and
heave are not replayed (the summary reports the largest tilt; with the default centre of mass it stays below
0.2 deg), nor is slip.

Rendering runs in a child process, because MuJoCo picks its OpenGL backend once, when it is first imported:
the child tries ``MUJOCO_GL`` as set by the user, else EGL, then OSMesa. Without any, :func:`render_gif` returns
the reason in one line and writes nothing.
"""

from __future__ import annotations

import math
import os
import pickle
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

BACKENDS = ("egl", "osmesa")


def render_gif(plant, result, path: str | Path, *, frames: int = 120, fps: int = 20,
               size: tuple[int, int] = (480, 360)) -> str | None:
    """Write ``path`` (a GIF of ``result`` on ``plant``); return None, or why no GL backend could render it.

    Nothing is written unless the whole GIF is (it is rendered to a temporary file, then renamed)."""
    path = Path(path)
    if len(result.t) == 0:
        return f"nothing to render: the run recorded no state ({result.message})"
    if frames < 2:
        raise ValueError(f"frames = {frames!r}: must be at least 2")
    idx = np.unique(np.linspace(0, len(result.t) - 1, min(frames, len(result.t))).astype(int))
    job = {"plant": plant, "t": np.asarray(result.t), "x": np.asarray(result.x), "xi_d": np.asarray(result.xi_d),
           "frames": idx, "fps": int(fps), "size": tuple(int(s) for s in size)}
    user = os.environ.get("MUJOCO_GL", "").strip().lower()
    backends = ([user] if user else []) + [b for b in BACKENDS if b != user]
    errors = []
    with tempfile.TemporaryDirectory(prefix="omniadapt-render-") as tmp:
        job_file, gif = Path(tmp) / "job.pkl", Path(tmp) / "out.gif"
        job_file.write_bytes(pickle.dumps(job))
        for backend in backends:
            env = dict(os.environ, MUJOCO_GL=backend, PYOPENGL_PLATFORM=backend)
            proc = subprocess.run([sys.executable, "-m", "omniadapt.plants.render", str(job_file), str(gif)],
                                  env=env, capture_output=True, text=True, timeout=600)
            if proc.returncode == 0 and gif.exists():
                path.parent.mkdir(parents=True, exist_ok=True)
                shutil.move(gif, path)  # the temporary folder may be on another file system (tmpfs)
                return None
            last = (proc.stderr.strip().splitlines() or ["failed"])[-1]
            errors.append(f"{backend}: {last[:160]}")
    return "no OpenGL backend could render offscreen (" + "; ".join(errors) + ")"


def _wheel_angles(t: np.ndarray, x: np.ndarray, robot) -> np.ndarray:
    """phi_i(t) = integral of (H xi_dot)_i / r (8), trapezoidal on the recorded rows, shape (len(t), N)."""
    from ..model import wheel_matrix

    rate = np.array([wheel_matrix(xk[2], robot) @ xk[3:] for xk in x]) / robot.geometry.r
    phi = np.zeros_like(rate)
    if len(t) > 1:
        phi[1:] = np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(t)[:, None], axis=0)
    return phi


def _render(job: dict, out: Path) -> None:
    import mujoco
    from PIL import Image, ImageDraw

    plant, t, x, xi_d = job["plant"], job["t"], job["x"], job["xi_d"]
    width, height = job["size"]
    rest = plant.start(np.zeros(6)).data  # settled at rest: its height and the wheels' resting angles
    z, qpos_rest = float(rest.qpos[2]), rest.qpos.copy()
    m = _render_model(plant)
    d = mujoco.MjData(m)
    wheel_q = [m.jnt_qposadr[m.joint(f"wheel{i + 1}").id] for i in range(plant.robot.n_wheels)]
    phi = _wheel_angles(t, x, plant.robot)
    lo = np.minimum(x[:, :2].min(axis=0), xi_d[:, :2].min(axis=0)) - plant.robot.geometry.l
    hi = np.maximum(x[:, :2].max(axis=0), xi_d[:, :2].max(axis=0)) + plant.robot.geometry.l
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = [*(0.5 * (lo + hi)), 0.0]
    cam.distance = 1.6 * float(np.max(hi - lo)) + 0.5
    cam.elevation, cam.azimuth = -55.0, 90.0
    images = []
    with mujoco.Renderer(m, height, width) as renderer:
        for k in job["frames"]:
            d.qpos[:] = qpos_rest
            d.qpos[0:3] = [x[k, 0], x[k, 1], z]
            d.qpos[3:7] = [math.cos(x[k, 2] / 2), 0.0, 0.0, math.sin(x[k, 2] / 2)]
            d.qpos[wheel_q] = qpos_rest[wheel_q] + phi[k]
            mujoco.mj_kinematics(m, d)
            renderer.update_scene(d, cam)
            scene = renderer.scene
            _add_path(scene, xi_d[:, :2], [0.3, 0.3, 0.3, 1.0], 0.004)  # the reference, grey
            _add_path(scene, x[: k + 1, :2], [0.1, 0.35, 0.9, 1.0], 0.006)  # where P has been, blue
            img = Image.fromarray(renderer.render())
            draw = ImageDraw.Draw(img)
            draw.rectangle((4, 4, 196, 22), fill=(255, 255, 255))
            draw.text((8, 8), f"MuJoCo plant, t = {t[k]:5.1f} s", fill=(0, 0, 0))
            images.append(img)
    images[0].save(out, save_all=True, append_images=images[1:], duration=int(1000 / job["fps"]), loop=0)


def _render_model(plant):
    """The plant's model with a checkered floor, no shadows and coarser meshes: same bodies and joints, so the
    physics model's qpos applies; software OpenGL renders a frame in ~0.1 s instead of ~0.6 s."""
    import mujoco

    spec = plant.spec()
    tex = spec.add_texture(name="grid", type=mujoco.mjtTexture.mjTEXTURE_2D,
                           builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER, width=256, height=256,
                           rgb1=[0.86, 0.86, 0.82], rgb2=[0.74, 0.74, 0.70])
    mat = spec.add_material(name="grid", texrepeat=[8, 8], texuniform=True)
    mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = tex.name
    floor = next(g for g in spec.geoms if g.name == "floor")
    floor.material, floor.rgba = "grid", [1, 1, 1, 1]
    for light in spec.lights:
        light.castshadow = False
    spec.visual.quality.numslices, spec.visual.quality.numstacks = 12, 8
    spec.visual.headlight.ambient, spec.visual.headlight.diffuse = [0.45] * 3, [0.6] * 3
    return spec.compile()


def _add_path(scene, xy: np.ndarray, rgba, width: float) -> None:
    """Draw a polyline on the floor as connector geoms added to the scene (as many as fit)."""
    import mujoco

    step = max(1, len(xy) // 100)
    pts = xy[::step]
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        if scene.ngeom >= scene.maxgeom or np.allclose(a, b):
            continue
        g = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_CAPSULE, np.zeros(3), np.zeros(3), np.eye(3).ravel(),
                            np.asarray(rgba, dtype=np.float32))
        mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_CAPSULE, width, [a[0], a[1], 0.002], [b[0], b[1], 0.002])
        scene.ngeom += 1


if __name__ == "__main__":  # the child process of render_gif
    _render(pickle.loads(Path(sys.argv[1]).read_bytes()), Path(sys.argv[2]))
