"""Video of runs: ``recording.mp4`` (H.264) rendered headless from a run directory's recording.

A finished run directory holds everything a video needs: ``summary.json`` names the experiment and
its settings (``config``), from which the rig's model is compiled again, and ``recording.mcap``
holds the trajectory at the recorder's rate (100 Hz): ``/joint_states`` the hinge and slide
positions, ``/tf`` the world pose of every body (free joints and mocap bodies are set from it).
Each frame sets ``MjData.qpos`` from the recording, interpolated to the frame's time, runs
``mj_forward`` and renders with :class:`mujoco.Renderer`.

Frames: ``n = round(duration * fps / speed)`` (half up, at least 1), frame ``k`` shows sim time
``k * speed / fps``; ``duration`` is the run's ``sim_time_s``. ``speed`` 1 is real time, 0.25 four
times slower. Hinge/slide/free positions are interpolated linearly between the two neighbouring
samples, quaternions normalised (nlerp).

Camera: by default a free camera looking at the rig's root body (:func:`root_body`) from its right
side (the sagittal x-z plane, +x to the right of the picture, 12 degrees from above so the treadmill
shows), framing the rig's subtree and the floor at the first frame, following the root body in x
and y when it moves freely (a walker) and still for a rig bolted to the world; or a camera of the
model, by name. On a CPU rasteriser (Mesa llvmpipe) shadows and reflections are left out: they
cost ~4x a plain frame there.

OpenGL: ``MUJOCO_GL`` is read once, when ``mujoco`` is imported, and a process cannot switch
backends afterwards. :func:`render_in_subprocess` (what the command line uses) therefore probes
EGL, then OSMesa, in throwaway processes (or only the user's own ``MUJOCO_GL``), compiles the model
and checks the camera itself, and renders in a child process with the backend that works, handing
it the model as an MJB file (so the child imports no experiments). :func:`render` renders in this
process, with whatever backend ``mujoco`` was imported with.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

from .errors import BadInput

__all__ = ["render", "render_in_subprocess", "frame_count", "parse_size", "check_options",
           "check_camera", "DEFAULT_FPS", "DEFAULT_SIZE", "VIDEO_FILE"]

DEFAULT_FPS = 30.0
DEFAULT_SIZE = (640, 480)
VIDEO_FILE = "recording.mp4"
_INSTALL = "video needs PyAV: pip install 'leg-testbench[video]'"
_GL_BACKENDS = ("egl", "osmesa")
_MAX_SIDE = 4096


# ---------------------------------------------------------------------------------------------
# Options
# ---------------------------------------------------------------------------------------------
def frame_count(duration: float, fps: float = DEFAULT_FPS, speed: float = 1.0) -> int:
    """Frames of a video of `duration` sim seconds: round(duration * fps / speed), half up, >= 1.
    (The 1e-9 absorbs float noise such as 0.5000000000000003 s.)"""
    return max(1, math.floor(duration * fps / speed + 0.5 + 1e-9))


def parse_size(text: str) -> tuple[int, int]:
    """'WxH' -> (W, H): even numbers (H.264 in yuv420p) from 16 to 4096."""
    w, sep, h = str(text).lower().partition("x")
    try:
        size = (int(w), int(h))
    except ValueError:
        size = None
    if not sep or size is None:
        raise BadInput(f"--video-size expects WIDTHxHEIGHT in pixels, e.g. 640x480; got {text!r}")
    if not all(16 <= s <= _MAX_SIDE and s % 2 == 0 for s in size):
        raise BadInput(f"--video-size {text}: width and height must be even numbers from 16 to {_MAX_SIDE} "
                       f"(H.264, yuv420p)")
    return size


def check_options(speed: float, fps: float = DEFAULT_FPS) -> None:
    if not (math.isfinite(speed) and 1e-3 <= speed <= 1e3):
        raise BadInput(f"--video-speed must be a number from 0.001 to 1000 (1 = real time, 0.25 = 4x slow "
                       f"motion), got {speed}")
    if not (math.isfinite(fps) and 1 <= fps <= 240):
        raise BadInput(f"fps must be from 1 to 240, got {fps}")


def check_av() -> None:
    import importlib.util

    if importlib.util.find_spec("av") is None:
        raise BadInput(_INSTALL)


def camera_names(model) -> list[str]:
    import mujoco

    return [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_CAMERA, i) or f"camera_{i}" for i in range(model.ncam)]


def _check_camera_name(model, camera: str | None) -> None:
    if camera is None:
        return
    names = camera_names(model)
    if camera not in names:
        listed = ", ".join(names) if names else "none (leave out --camera for the default side view)"
        raise BadInput(f"unknown camera {camera!r}; the model's cameras: {listed}")


def check_camera(experiment, overrides: dict[str, Any] | None, camera: str | None) -> None:
    """Before a run: the camera must be one of the model's (compiles the rig once more)."""
    if camera is not None:
        _check_camera_name(_rig_model(experiment, overrides or {}), camera)


# ---------------------------------------------------------------------------------------------
# The model and the trajectory of a run
# ---------------------------------------------------------------------------------------------
def _rig_model(experiment, values: dict[str, Any]):
    """The rig's compiled model for these --set values (rig keys and `scene`; the rest is ignored:
    an experiment's setup() does not change what the model looks like)."""
    from .experiment import SCENE_PARAM
    from .registry import get_rig
    from .rig import Rig

    rig_def = get_rig(experiment.rig)
    merged = experiment.with_defaults(values)
    rig_keys = {p.name for p in rig_def.params}
    exp_keys = {p.name for p in experiment.params}
    rig_over = {k: v for k, v in merged.items() if k in rig_keys and k not in exp_keys}
    return Rig(rig_def, rig_over, scene=merged.get(SCENE_PARAM.name) or None).model


def load_summary(run_dir: Path) -> dict[str, Any]:
    path = Path(run_dir) / "summary.json"
    if not Path(run_dir).is_dir():
        raise BadInput(f"run directory not found: {run_dir}")
    try:
        summary = json.loads(path.read_text())
    except FileNotFoundError:
        raise BadInput(f"{run_dir} is not a run directory (no summary.json)") from None
    except (json.JSONDecodeError, UnicodeDecodeError):
        raise BadInput(f"{path} is not valid JSON") from None
    if not isinstance(summary, dict) or "experiment" not in summary:
        raise BadInput(f"{path} does not name an experiment")
    return summary


def run_model(summary: dict[str, Any]):
    from .registry import get_experiment

    return _rig_model(get_experiment(summary["experiment"]), dict(summary.get("config") or {}))


def _protobuf_fields(buf: bytes) -> list[tuple[int, int, Any]]:
    """(field number, wire type, value) of one protobuf message: varints as int, fixed64 as 8 bytes,
    length-delimited as bytes (the recorder's messages use nothing else; fixed32 is skipped)."""
    out, i, n = [], 0, len(buf)
    while i < n:
        key, i = _read_varint(buf, i)
        field, wire = key >> 3, key & 7
        if wire == 0:
            value, i = _read_varint(buf, i)
        elif wire == 1:
            value, i = buf[i:i + 8], i + 8
        elif wire == 2:
            length, i = _read_varint(buf, i)
            value, i = buf[i:i + length], i + length
        elif wire == 5:
            value, i = buf[i:i + 4], i + 4
        else:
            raise ValueError(f"protobuf wire type {wire} not supported")
        out.append((field, wire, value))
    return out


def _read_varint(buf: bytes, i: int) -> tuple[int, int]:
    value = shift = 0
    while True:
        b = buf[i]
        i += 1
        value |= (b & 0x7F) << shift
        if not b & 0x80:
            return value, i
        shift += 7


def _double(raw: bytes) -> float:
    import struct

    return struct.unpack("<d", raw)[0]


@dataclass
class Trajectory:
    """Recorded samples turned into model coordinates."""

    t: "np.ndarray"            # (n,) sim time [s]  # noqa: F821
    qpos: "np.ndarray"         # (n, nq)
    mocap: "np.ndarray"        # (n, nmocap, 7): pos + quat (w x y z)
    quat_slices: list[slice]   # qpos ranges that hold quaternions (free, ball joints)


def read_trajectory(mcap_path: Path, model) -> Trajectory:
    """qpos (and mocap poses) at every recorded sample of ``recording.mcap``. Joints missing from the
    recording keep their qpos0."""
    import mujoco
    import numpy as np
    from mcap.reader import make_reader

    J = mujoco.mjtJoint
    jname = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint_{j}" for j in range(model.njnt)]
    bname = ["world"] + [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or f"body_{b}"
                         for b in range(1, model.nbody)]
    scalar_adr = {jname[j]: int(model.jnt_qposadr[j]) for j in range(model.njnt)
                  if int(model.jnt_type[j]) in (int(J.mjJNT_HINGE), int(J.mjJNT_SLIDE))}
    free = {bname[model.jnt_bodyid[j]]: int(model.jnt_qposadr[j]) for j in range(model.njnt)
            if int(model.jnt_type[j]) == int(J.mjJNT_FREE)}
    # a ball joint is recovered from its body's and its parent's world orientation when it is its
    # body's only joint
    ball = {bname[model.jnt_bodyid[j]]: j for j in range(model.njnt)
            if int(model.jnt_type[j]) == int(J.mjJNT_BALL) and model.body_jntnum[model.jnt_bodyid[j]] == 1}
    mocap = {bname[b]: int(model.body_mocapid[b]) for b in range(model.nbody) if model.body_mocapid[b] >= 0}
    need_tf = bool(free or ball or mocap)

    joint_rows: dict[int, dict[str, float]] = {}
    tf_rows: dict[int, dict[str, tuple[list[float], list[float]]]] = {}
    try:
        with open(mcap_path, "rb") as f:
            topics = ["/joint_states"] + (["/tf"] if need_tf else [])
            for _schema, channel, message in make_reader(f).iter_messages(topics=topics):
                if channel.topic == "/joint_states":
                    joint_rows[message.log_time] = _joint_positions(message.data)
                else:
                    tf_rows[message.log_time] = _frame_poses(message.data)
    except FileNotFoundError:
        raise BadInput(f"no recording.mcap in {mcap_path.parent}: a video is rendered from it "
                       f"(the run was made with --no-mcap?)") from None
    except Exception as exc:  # a truncated or foreign file
        raise BadInput(f"{mcap_path}: not a readable recording ({type(exc).__name__}: {exc})") from None
    stamps = sorted(set(joint_rows) | set(tf_rows))
    if not stamps:
        raise BadInput(f"{mcap_path} holds no samples (/joint_states, /tf)")
    n = len(stamps)
    qpos = np.tile(model.qpos0, (n, 1))
    mocap_pose = np.zeros((n, model.nmocap, 7))
    mocap_pose[:, :, 3] = 1.0
    for i, stamp in enumerate(stamps):
        for name, value in joint_rows.get(stamp, {}).items():
            adr = scalar_adr.get(name)
            if adr is not None:
                qpos[i, adr] = value
        poses = tf_rows.get(stamp, {})
        for name, adr in free.items():
            if name in poses:
                qpos[i, adr:adr + 3], qpos[i, adr + 3:adr + 7] = poses[name]
        for name, m in mocap.items():
            if name in poses:
                mocap_pose[i, m, :3], mocap_pose[i, m, 3:] = poses[name]
        for name, j in ball.items():
            b = int(model.jnt_bodyid[j])
            parent = bname[model.body_parentid[b]]
            if name in poses and (parent in poses or parent == "world"):
                q_parent = np.array(poses[parent][1]) if parent != "world" else np.array([1.0, 0, 0, 0])
                frame = np.zeros(4)
                mujoco.mju_mulQuat(frame, q_parent, model.body_quat[b])
                mujoco.mju_negQuat(frame, frame)
                q = np.zeros(4)
                mujoco.mju_mulQuat(q, frame, np.array(poses[name][1]))
                adr = int(model.jnt_qposadr[j])
                qpos[i, adr:adr + 4] = q
    quat_slices = [slice(adr + 3, adr + 7) for adr in free.values()]
    quat_slices += [slice(int(model.jnt_qposadr[j]), int(model.jnt_qposadr[j]) + 4) for j in ball.values()]
    return Trajectory(np.array(stamps, dtype=float) * 1e-9, qpos, mocap_pose, quat_slices)


def _joint_positions(data: bytes) -> dict[str, float]:
    """foxglove.JointStates -> {name: position}."""
    out = {}
    for field, _wire, value in _protobuf_fields(data):
        if field == 2:   # JointState: 1 name, 2 position
            name, pos = None, 0.0
            for f, w, v in _protobuf_fields(value):
                if f == 1:
                    name = v.decode()
                elif f == 2 and w == 1:
                    pos = _double(v)
            if name is not None:
                out[name] = pos
    return out


def _frame_poses(data: bytes) -> dict[str, tuple[list[float], list[float]]]:
    """foxglove.FrameTransforms -> {child frame: ([x, y, z], [w, x, y, z])}."""
    out = {}
    for field, _wire, value in _protobuf_fields(data):
        if field != 1:
            continue
        child, pos, quat = None, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]   # x y z w
        for f, _w, v in _protobuf_fields(value):
            if f == 3:
                child = v.decode()
            elif f in (4, 5):
                target = pos if f == 4 else quat
                for k, _kw, d in _protobuf_fields(v):
                    if 1 <= k <= len(target):
                        target[k - 1] = _double(d)
        if child is not None:
            out[child] = (pos, [quat[3], quat[0], quat[1], quat[2]])
    return out


def _sample(traj: Trajectory, t: float):
    """qpos and mocap poses at time t: linear between the neighbouring samples, quaternions nlerp."""
    import numpy as np

    ts = traj.t
    i = int(np.clip(np.searchsorted(ts, t, side="right") - 1, 0, len(ts) - 1))
    if i + 1 >= len(ts) or t <= ts[i]:
        return traj.qpos[i].copy(), traj.mocap[i].copy()
    w = (t - ts[i]) / (ts[i + 1] - ts[i])
    a, b = traj.qpos[i], traj.qpos[i + 1].copy()
    for s in traj.quat_slices:
        if np.dot(a[s], b[s]) < 0:
            b[s] = -b[s]
    q = (1 - w) * a + w * b
    for s in traj.quat_slices:
        q[s] /= np.linalg.norm(q[s]) or 1.0
    ma, mb = traj.mocap[i], traj.mocap[i + 1].copy()
    flip = np.sum(ma[:, 3:] * mb[:, 3:], axis=1) < 0
    mb[flip, 3:] *= -1
    m = (1 - w) * ma + w * mb
    if m.size:
        m[:, 3:] /= np.linalg.norm(m[:, 3:], axis=1, keepdims=True)
    return q, m


# ---------------------------------------------------------------------------------------------
# Camera
# ---------------------------------------------------------------------------------------------
def root_body(model) -> int:
    """The body the default camera follows: of the world's children, the one with the most degrees
    of freedom beneath it (ties: the heavier subtree), leaving out treadmills (bodies holding a belt
    joint, see leg_testbench.treadmill) unless there is nothing else."""
    import mujoco
    import numpy as np

    from .treadmill import SINGLE_BELT, SPLIT_BELTS

    belts = {mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in SINGLE_BELT + SPLIT_BELTS} - {-1}
    tops = [b for b in range(1, model.nbody) if model.body_parentid[b] == 0]
    if not tops:
        return 0
    dofs = np.zeros(model.nbody, dtype=int)
    treadmill = set()
    for b in range(1, model.nbody):
        top = int(model.body_rootid[b])
        dofs[top] += int(model.body_dofnum[b])
        adr, num = int(model.body_jntadr[b]), int(model.body_jntnum[b])
        if any(j in belts for j in range(adr, adr + num)):
            treadmill.add(top)
    candidates = [b for b in tops if b not in treadmill] or tops
    return max(candidates, key=lambda b: (dofs[b], float(model.body_subtreemass[b])))


class _SideCamera:
    """A free camera on the right of the rig (azimuth 90: looking towards +y, so +x runs to the right
    of the picture), slightly from above, far enough to hold the root body's subtree and the floor
    under it at the first frame. It follows the root body in x and y when that body moves freely
    (a walker); a rig bolted to the world gets a still camera. Its height stays put, so a fall or a
    squat shows as motion, not as a moving camera."""

    def __init__(self, model, data, body: int, aspect: float):
        import mujoco

        self.body = body
        self.follows = bool(body) and int(model.body_weldid[body]) != 0
        in_tree = [g for g in range(model.ngeom)
                   if body and model.body_rootid[model.geom_bodyid[g]] == body
                   and int(model.geom_type[g]) != int(mujoco.mjtGeom.mjGEOM_PLANE)
                   and model.geom_rgba[g][3] > 0]
        tan = math.tan(math.radians(float(model.vis.global_.fovy) or 45.0) / 2)
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.azimuth, cam.elevation = 90.0, -12.0
        if in_tree:
            r = model.geom_rbound[in_tree][:, None]
            lo = (data.geom_xpos[in_tree] - r).min(axis=0)
            hi = (data.geom_xpos[in_tree] + r).max(axis=0)
            lo[2] = min(lo[2], 0.0)   # the floor / belt under it
            half = (hi - lo) / 2
            half[0] = max(half[0], 0.5 * half[2], 0.3)
            half[2] = max(half[2], 0.3)
            cam.lookat[:] = (hi + lo) / 2
            cam.distance = 1.15 * max(half[2] / tan, half[0] / (tan * aspect)) + half[1]
        else:
            cam.lookat[:] = model.stat.center
            cam.distance = 1.5 * max(float(model.stat.extent), 0.3) / tan
        self.offset = cam.lookat[:2] - data.xpos[body][:2] if body else 0.0
        self.cam = cam

    def update(self, data):
        if self.follows:
            self.cam.lookat[:2] = data.xpos[self.body][:2] + self.offset
        return self.cam


# ---------------------------------------------------------------------------------------------
# Rendering
# ---------------------------------------------------------------------------------------------
def render(run_dir: str | Path, out: str | Path | None = None, *, fps: float = DEFAULT_FPS, speed: float = 1.0,
           size: tuple[int, int] = DEFAULT_SIZE, camera: str | None = None, progress: bool = False,
           model=None) -> dict[str, Any]:
    """Render a finished run's recording to an MP4 in this process (MUJOCO_GL must already suit a
    headless machine, e.g. ``egl``). ``model``: the run's MjModel when the caller has it (default:
    compiled again from summary.json). Returns {"path", "frames", "fps", "speed", "size", "camera",
    "duration_s"}; adds the file to summary.json's "files" when it lies in the run directory."""
    run_dir = Path(run_dir)
    check_options(speed, fps)
    width, height = size
    summary = load_summary(run_dir)
    try:
        import av
    except ImportError:
        raise BadInput(_INSTALL) from None
    import mujoco

    model = run_model(summary) if model is None else model
    _check_camera_name(model, camera)
    traj = read_trajectory(run_dir / "recording.mcap", model)
    duration = float(summary.get("sim_time_s") or traj.t[-1])
    n = frame_count(duration, fps, speed)
    out = Path(out) if out is not None else run_dir / VIDEO_FILE
    out.parent.mkdir(parents=True, exist_ok=True)

    model.vis.global_.offwidth = max(int(model.vis.global_.offwidth), width)
    model.vis.global_.offheight = max(int(model.vis.global_.offheight), height)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    renderer = _renderer(model, width, height)
    fast = _software_gl(renderer)
    body = root_body(model)
    side = _SideCamera(model, data, body, width / height) if camera is None else None
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=n, desc=f"video {out.name}", unit="frame", file=sys.stderr, leave=False)
    tmp = out.with_name(f".{out.name}.{os.getpid()}.part")
    try:
        with av.open(str(tmp), mode="w", format="mp4") as container:
            stream = container.add_stream(_h264(av), rate=_rate(fps))
            stream.width, stream.height, stream.pix_fmt = width, height, "yuv420p"
            stream.options = {"crf": "23", "preset": "veryfast"}
            for k in range(n):
                qpos, mocap = _sample(traj, k * speed / fps)
                data.qpos[:] = qpos
                if model.nmocap:
                    data.mocap_pos[:], data.mocap_quat[:] = mocap[:, :3], mocap[:, 3:]
                mujoco.mj_forward(model, data)
                renderer.update_scene(data, camera=camera if side is None else side.update(data))
                _fast_flags(renderer, fast)
                frame = av.VideoFrame.from_ndarray(renderer.render(), format="rgb24")
                for packet in stream.encode(frame):
                    container.mux(packet)
                if bar is not None:
                    bar.update(1)
            for packet in stream.encode():
                container.mux(packet)
        os.replace(tmp, out)
    finally:
        renderer.close()
        if bar is not None:
            bar.close()
        if tmp.exists():
            tmp.unlink()
    _note_in_summary(run_dir, out, summary)
    return {"path": str(out), "frames": n, "fps": fps, "speed": speed, "size": [width, height],
            "camera": camera or (f"side view of {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, body) or 'world'}"
                                + (", following it" if side.follows else "")),
            "duration_s": duration}


def _rate(fps: float):
    from fractions import Fraction

    return Fraction(fps).limit_denominator(1001)


def _h264(av) -> str:
    for name in ("libx264", "h264"):
        try:
            av.codec.Codec(name, "w")
            return name
        except Exception:
            continue
    raise BadInput("this PyAV build has no H.264 encoder (libx264); reinstall it: pip install --force-reinstall av")


def _software_gl(renderer) -> bool:
    """True on a CPU rasteriser (Mesa llvmpipe/softpipe, as on a machine without a GPU): there
    shadows and reflections cost ~5x a plain frame (measured 0.34 s vs 0.08 s per 640x480 frame on
    llvmpipe, 2 cores), so they are left out."""
    try:
        from OpenGL import GL

        renderer._gl_context.make_current()
        name = (GL.glGetString(GL.GL_RENDERER) or b"").decode(errors="replace").lower()
    except Exception:
        return False
    return any(s in name for s in ("llvmpipe", "softpipe", "swrast", "software"))


def _fast_flags(renderer, fast: bool) -> None:
    if fast:
        import mujoco

        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0


def _renderer(model, width: int, height: int):
    import mujoco

    try:
        return mujoco.Renderer(model, height=height, width=width)
    except Exception as exc:
        backend = os.environ.get("MUJOCO_GL") or "default"
        raise BadInput(f"no OpenGL context for headless rendering (MUJOCO_GL={backend}): "
                       f"{_clip(' '.join(str(exc).split()))}") from None


def _clip(text: str, n: int = 160) -> str:
    return text if len(text) <= n else text[:n - 3].rstrip() + "..."


def _note_in_summary(run_dir: Path, out: Path, summary: dict[str, Any]) -> None:
    try:
        if out.resolve().parent != run_dir.resolve() or not isinstance(summary.get("files"), list):
            return
        if out.name not in summary["files"]:
            summary["files"] = sorted(summary["files"] + [out.name])
            (run_dir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    except OSError:
        pass   # the video is there; the listing is a convenience


# ---------------------------------------------------------------------------------------------
# A child process with a working GL backend (what the command line uses)
# ---------------------------------------------------------------------------------------------
_PROBE = "import mujoco; mujoco.Renderer(mujoco.MjModel.from_xml_string('<mujoco/>'), 16, 16).close()"


def _gl_env(backend: str | None) -> dict[str, str]:
    env = dict(os.environ)
    if backend is not None:   # our choice: PyOpenGL must follow it
        env["MUJOCO_GL"] = backend
        env.pop("PYOPENGL_PLATFORM", None)
    return env


def gl_backend() -> str | None:
    """The MUJOCO_GL to render with: the user's own if set, else egl, else osmesa (each probed in a
    throwaway process, once per process). None: the user's MUJOCO_GL works and is kept. BadInput if
    none works."""
    user = os.environ.get("MUJOCO_GL", "").strip()
    if user not in _WORKING:
        _WORKING[user] = _probe_gl(user)
    return _WORKING[user]


_WORKING: dict[str, str | None] = {}


def _probe_gl(user: str) -> str | None:
    tries = [None] if user else list(_GL_BACKENDS)
    failures = []
    for backend in tries:
        try:
            probe = subprocess.run([sys.executable, "-c", _PROBE], env=_gl_env(backend), capture_output=True,
                                   text=True, timeout=120)
            if probe.returncode == 0:
                return backend
            lines = [line.strip() for line in probe.stderr.splitlines() if line.strip()]
            why = _clip(lines[-1]) if lines else f"exit {probe.returncode}"
        except subprocess.TimeoutExpired:
            why = "timed out"
        failures.append(f"MUJOCO_GL={backend or user}: {why}")
    hint = "" if user else "; install EGL (libegl1 and a GPU driver, or Mesa) or OSMesa (libosmesa6)"
    raise BadInput("no OpenGL backend for headless rendering (" + "; ".join(failures) + ")" + hint)


def render_in_subprocess(run_dir: str | Path, out: str | Path | None = None, *, fps: float = DEFAULT_FPS,
                         speed: float = 1.0, size: tuple[int, int] = DEFAULT_SIZE, camera: str | None = None,
                         progress: bool = False, quiet: bool = False, backend: str | None = "probe") -> int:
    """Render in a child process whose MUJOCO_GL is one that works here. Returns its exit code
    (0 ok, 2 bad input: its one line is on stderr). Bad options, a run directory without a summary
    and an unknown camera raise BadInput here first. The model is compiled here and handed over as
    an MJB file, so the child loads no experiments."""
    import tempfile

    import mujoco

    check_options(speed, fps)
    check_av()
    model = run_model(load_summary(Path(run_dir)))
    _check_camera_name(model, camera)
    if backend == "probe":
        backend = gl_backend()
    with tempfile.TemporaryDirectory(prefix="leg_testbench-video-") as tmp:
        mjb = Path(tmp) / "model.mjb"
        mujoco.mj_saveModel(model, str(mjb), None)
        return _child(run_dir, out, mjb, fps=fps, speed=speed, size=size, camera=camera, progress=progress,
                      quiet=quiet, backend=backend)


def _child(run_dir, out, mjb: Path, *, fps, speed, size, camera, progress, quiet, backend) -> int:
    package_parent = str(Path(__file__).resolve().parent.parent)
    code = (f"import sys; sys.path.insert(0, {package_parent!r}); "
            "from leg_testbench.video import main; sys.exit(main(sys.argv[1:]))")
    argv = [str(run_dir), "--fps", repr(float(fps)), "--video-speed", repr(float(speed)),
            "--video-size", f"{size[0]}x{size[1]}"]
    argv += ["--out", str(out)] if out is not None else []
    argv += ["--model", str(mjb)]
    argv += ["--camera", camera] if camera is not None else []
    argv += ["--progress"] if progress else []
    argv += ["--quiet"] if quiet else []
    return subprocess.call([sys.executable, "-c", code, *argv], env=_gl_env(backend))


def main(argv: Sequence[str] | None = None) -> int:
    """The child process: ``python -m leg_testbench.video RUN_DIR [...]`` (MUJOCO_GL set by the caller)."""
    import argparse

    p = argparse.ArgumentParser(prog="leg_testbench.video")
    p.add_argument("run_dir")
    p.add_argument("--out")
    p.add_argument("--model", help="the run's compiled model (.mjb); default: compiled from summary.json")
    p.add_argument("--fps", type=float, default=DEFAULT_FPS)
    p.add_argument("--video-speed", type=float, default=1.0)
    p.add_argument("--video-size", default=f"{DEFAULT_SIZE[0]}x{DEFAULT_SIZE[1]}")
    p.add_argument("--camera")
    p.add_argument("--progress", action="store_true")
    p.add_argument("--quiet", action="store_true")
    args = p.parse_args(argv)
    try:
        model = None
        if args.model:
            import mujoco

            model = mujoco.MjModel.from_binary_path(args.model)
        info = render(args.run_dir, args.out, fps=args.fps, speed=args.video_speed,
                      size=parse_size(args.video_size), camera=args.camera, progress=args.progress, model=model)
    except BadInput as exc:
        print(f"leg-testbench: error: {exc}", file=sys.stderr)
        return 2
    if not args.quiet:
        print(f"video: {info['frames']} frames, {info['size'][0]}x{info['size'][1]} at {info['fps']:g} fps, "
              f"speed x{info['speed']:g}, camera {info['camera']} -> {info['path']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
