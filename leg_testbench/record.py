"""Recordings: one `Recorder`, two writers (Rerun ``.rrd`` and Foxglove MCAP), decimated and batched.

`Recorder.sample` only copies arrays into preallocated buffers; every `chunk` samples (by default
one second of simulated time) the buffers are handed to the writers, which encode a whole chunk at
once and flush it to the files: after a SIGKILL everything up to the last flush stays readable (the
MCAP chunks are complete; the .rrd lacks only its footer).

- Rerun: geometry and welded bodies once, as static data; per chunk one `send_record_batch`
  holding every moving body's pose and every scalar as columns on the `sim_time` timeline (one
  `log` costs ~0.1 ms and one `send_columns` ~0.2 ms, so per-sample or per-entity calls would
  dominate a run). Scalars are plot lines of a few entities (`/plots/sensors`, one line per
  sensor; `/plots/joints/position`, one line per joint), named by a static `SeriesLines`: Rerun
  spends ~0.1 ms per entity and batch whatever its width.
- MCAP: `/tf` and `/joint_states` are protobuf messages of the SDK's own schemas
  (`foxglove.messages.FrameTransforms` / `JointStates`). Building SDK message objects costs
  ~15-30 µs per sample, so the bytes of a whole chunk are encoded by numba kernels
  (`leg_testbench.protobuf`) and logged raw on `foxglove.Channel`s carrying the SDK schemas. The
  encoding is plain protobuf (every field written explicitly), so any protobuf reader, Foxglove
  included, decodes it. Scalars go to one JSON channel per top-level group (`/sensors`,
  `/commands`, ...), formatted by Arrow in C++ for the whole chunk at once. `/scene` (SceneUpdate)
  is logged once.

In the compiled loop (`leg_testbench.compiled`) the loop itself copies each due sample into the
buffers (`Recorder.compiled`) and hands back to Python only when a chunk is full.

Both writers use the MuJoCo body name as the frame: Rerun entity ``world/<body>``, MCAP frame id
``<body>`` (parent ``world``), so Foxglove shows the `/scene` entities moving with `/tf` unaided.
"""

from __future__ import annotations

import json
import math
import os
import uuid
from contextlib import contextmanager
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Sequence

import foxglove
import mujoco
import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import rerun as rr
import rerun.blueprint as rrb
from foxglove.channels import SceneUpdateChannel
from foxglove.mcap import MCAPCompression, MCAPWriteOptions
from foxglove.messages import (Color, CubePrimitive, CylinderPrimitive, FrameTransforms,
                               JointStates, Point3, Pose, Quaternion, SceneEntity, SceneUpdate,
                               SpherePrimitive, TriangleListPrimitive, Vector3)
from numba import njit
from rerun.chunk import Chunk

from . import protobuf

__all__ = ["Recorder"]

_G = mujoco.mjtGeom
_PLANE_HALF = 5.0       # half size [m] drawn for an infinite plane (MuJoCo size 0)
_PLANE_THICK = 0.002    # thickness [m] of the slab that stands in for a plane
_SLACK = 1e-6           # of a sample period: absorbs the float drift of data.time += dt


# ---------------------------------------------------------------------------------------------
# What gets recorded, extracted once from the model
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Geom:
    name: str
    body: int
    kind: int                      # mjtGeom
    size: np.ndarray               # model.geom_size row
    pos: np.ndarray                # local position in the body frame
    quat: np.ndarray               # local orientation in the body frame, w x y z
    rgba: np.ndarray               # 0..1
    vertices: np.ndarray | None = None   # meshes only, in the geom frame
    faces: np.ndarray | None = None


@dataclass(frozen=True)
class _Layout:
    bodies: list[str]              # index = body id; 0 is "world"
    moving: np.ndarray             # ids of bodies not welded to the world (incl. mocap)
    fixed_pose: np.ndarray         # (nbody, 7) xpos + xquat at qpos0, valid for welded bodies
    geoms: list[_Geom]
    joints: list[str]              # hinge and slide joints
    qadr: np.ndarray
    dadr: np.ndarray
    scalars: list[str]

    @cached_property
    def packed_bodies(self) -> tuple[np.ndarray, np.ndarray]:
        """Every body but the world, as protobuf.packed_names (the /tf frames): built once, not per chunk."""
        return protobuf.packed_names(self.bodies[1:])

    @cached_property
    def packed_joints(self) -> tuple[np.ndarray, np.ndarray]:
        return protobuf.packed_names(self.joints)


def _name(model: mujoco.MjModel, obj: mujoco.mjtObj, i: int, prefix: str) -> str:
    return mujoco.mj_id2name(model, obj, i) or f"{prefix}_{i}"


def _rgba(model: mujoco.MjModel, g: int) -> np.ndarray:
    mat = model.geom_matid[g]
    return np.array(model.mat_rgba[mat] if mat >= 0 else model.geom_rgba[g], dtype=float)


def _geoms(model: mujoco.MjModel) -> list[_Geom]:
    """Visible geoms: alpha > 0 and group <= 2 (visual groups), falling back to every visible geom
    of a body that has none in those groups, so collision-only bodies are still drawn."""
    drawable = {int(_G.mjGEOM_PLANE), int(_G.mjGEOM_SPHERE), int(_G.mjGEOM_CAPSULE),
                int(_G.mjGEOM_ELLIPSOID), int(_G.mjGEOM_CYLINDER), int(_G.mjGEOM_BOX),
                int(_G.mjGEOM_MESH)}
    by_body: dict[int, list[int]] = {}
    for g in range(model.ngeom):
        if int(model.geom_type[g]) in drawable and _rgba(model, g)[3] > 0:
            by_body.setdefault(int(model.geom_bodyid[g]), []).append(g)
    out = []
    for body, ids in by_body.items():
        visual = [g for g in ids if model.geom_group[g] <= 2]
        for g in visual or ids:
            out.append(_geom(model, g))
    return out


def _geom(model: mujoco.MjModel, g: int) -> _Geom:
    kind = int(model.geom_type[g])
    verts = faces = None
    if kind == _G.mjGEOM_MESH:
        m = model.geom_dataid[g]
        v0, nv = model.mesh_vertadr[m], model.mesh_vertnum[m]
        f0, nf = model.mesh_faceadr[m], model.mesh_facenum[m]
        verts = np.array(model.mesh_vert[v0:v0 + nv], dtype=np.float32)
        faces = np.array(model.mesh_face[f0:f0 + nf], dtype=np.uint32)
    return _Geom(_name(model, mujoco.mjtObj.mjOBJ_GEOM, g, "geom"), int(model.geom_bodyid[g]),
                 kind, model.geom_size[g].copy(), model.geom_pos[g].copy(),
                 model.geom_quat[g].copy(), _rgba(model, g), verts, faces)


def _layout(model: mujoco.MjModel, scalar_names: Sequence[str]) -> _Layout:
    bodies = ["world"] + [_name(model, mujoco.mjtObj.mjOBJ_BODY, b, "body")
                          for b in range(1, model.nbody)]
    moving = np.array([b for b in range(1, model.nbody) if model.body_weldid[b] != 0], dtype=int)
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)   # poses of welded bodies, which never change
    fixed = np.hstack([data.xpos, data.xquat])
    # int(): `np.int32(3) in (mjtJoint.mjJNT_HINGE,)` is False although `==` is True.
    hinge_slide = {int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)}
    joint_ids = [j for j in range(model.njnt) if int(model.jnt_type[j]) in hinge_slide]
    return _Layout(
        bodies=bodies, moving=moving, fixed_pose=fixed, geoms=_geoms(model),
        joints=[_name(model, mujoco.mjtObj.mjOBJ_JOINT, j, "joint") for j in joint_ids],
        qadr=np.array([model.jnt_qposadr[j] for j in joint_ids], dtype=int),
        dadr=np.array([model.jnt_dofadr[j] for j in joint_ids], dtype=int),
        scalars=list(scalar_names))


# ---------------------------------------------------------------------------------------------
# Sample buffers
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Samples:
    """One chunk as the writers see it: (n, ...) arrays, joints already selected."""
    t: np.ndarray
    xpos: np.ndarray      # (n, nbody, 3)
    xquat: np.ndarray     # (n, nbody, 4), w x y z
    q: np.ndarray         # (n, njoint) hinge/slide positions
    qd: np.ndarray
    tau: np.ndarray       # qfrc_actuator at the joints' dofs
    s: np.ndarray         # (n, nscalar)


class _Buffer:
    """Preallocated rows. Whole MuJoCo arrays are copied per sample (a contiguous copy is ~0.4 µs,
    fancy indexing several times that); joints are picked out once per chunk."""

    def __init__(self, rows: int, model: mujoco.MjModel, nscalar: int):
        z = np.zeros
        self.t, self.s = z(rows), z((rows, nscalar))
        self.xpos, self.xquat = z((rows, model.nbody, 3)), z((rows, model.nbody, 4))
        self.qpos, self.qvel, self.qfrc = z((rows, model.nq)), z((rows, model.nv)), z((rows, model.nv))
        self.count = np.zeros(1, dtype=np.int64)  # rows filled; an array, so the compiled loop fills them too

    @property
    def n(self) -> int:
        return int(self.count[0])

    @n.setter
    def n(self, value: int) -> None:
        self.count[0] = value

    def put(self, t: float, data: mujoco.MjData, scalars: np.ndarray) -> None:
        i = self.n
        self.t[i] = t
        self.xpos[i] = data.xpos
        self.xquat[i] = data.xquat
        self.qpos[i] = data.qpos
        self.qvel[i] = data.qvel
        self.qfrc[i] = data.qfrc_actuator
        self.s[i] = scalars
        self.n = i + 1       # only now does the row count (a failed copy leaves no half row)

    def take(self, layout: _Layout) -> _Samples:
        """The filled rows (copies where joints are selected, views otherwise); empties the buffer."""
        n, self.n = self.n, 0
        return _Samples(self.t[:n], self.xpos[:n], self.xquat[:n], self.qpos[:n, layout.qadr],
                        self.qvel[:n, layout.dadr], self.qfrc[:n, layout.dadr], self.s[:n])


def _time_ns(t: np.ndarray) -> np.ndarray:
    return np.maximum(np.rint(t * 1e9), 0).astype(np.int64)


# ---------------------------------------------------------------------------------------------
# Rerun writer
# ---------------------------------------------------------------------------------------------
def _u8(rgba: np.ndarray) -> list[int]:
    return [int(round(255 * float(c))) for c in np.clip(rgba, 0, 1)]


def _xyzw(wxyz: np.ndarray) -> np.ndarray:
    return np.asarray(wxyz)[..., [1, 2, 3, 0]]


def _rerun_shape(g: _Geom):
    """Rerun archetype for a geom, in the geom's own frame (MuJoCo conventions: half sizes,
    capsule/cylinder axis along local z)."""
    color, s = [_u8(g.rgba)], g.size
    if g.kind == _G.mjGEOM_BOX:
        return rr.Boxes3D(half_sizes=[s], colors=color, fill_mode="solid")
    if g.kind == _G.mjGEOM_PLANE:
        hx, hy = (s[0] or _PLANE_HALF), (s[1] or _PLANE_HALF)
        return rr.Boxes3D(half_sizes=[[hx, hy, _PLANE_THICK / 2]],
                          centers=[[0, 0, -_PLANE_THICK / 2]], colors=color, fill_mode="solid")
    if g.kind == _G.mjGEOM_SPHERE:
        return rr.Ellipsoids3D(half_sizes=[[s[0]] * 3], colors=color, fill_mode="solid")
    if g.kind == _G.mjGEOM_ELLIPSOID:
        return rr.Ellipsoids3D(half_sizes=[s], colors=color, fill_mode="solid")
    if g.kind == _G.mjGEOM_CAPSULE:   # Rerun capsules start at the origin and run along +z
        return rr.Capsules3D(lengths=[2 * s[1]], radii=[s[0]], translations=[[0, 0, -s[1]]],
                             colors=color, fill_mode="solid")
    if g.kind == _G.mjGEOM_CYLINDER:
        return rr.Cylinders3D(lengths=[2 * s[1]], radii=[s[0]], colors=color, fill_mode="solid")
    return rr.Mesh3D(vertex_positions=g.vertices, triangle_indices=g.faces, albedo_factor=color[0])


def _entity(*parts: str) -> str:
    return "/" + "/".join(rr.escape_entity_path_part(p) for p in parts)


class _ArrowColumns:
    """One Arrow record batch holding every temporal entity of a chunk.

    `send_columns` costs ~0.2 ms per call (per entity), mostly fixed overhead; one
    `send_record_batch` per chunk carrying all entities costs ~40 µs per entity. The Arrow fields
    (archetype, component, component type metadata) are copied from chunks that Rerun builds
    itself, so what is stored is exactly what `send_columns` would store.
    """

    def __init__(self, rows_max: int):
        t0 = [rr.TimeColumn("sim_time", duration=[0.0])]
        pose = Chunk.from_columns("/t", t0, rr.Transform3D.columns(
            translation=[[0.0, 0.0, 0.0]], quaternion=[[0.0, 0.0, 0.0, 1.0]])).to_record_batch().schema
        scalar = Chunk.from_columns("/t", t0, rr.Scalars.columns(scalars=[0.0])).to_record_batch().schema
        self.time_field = scalar.field("sim_time")
        self.translation = pose.field("Transform3D:translation")
        self.quaternion = pose.field("Transform3D:quaternion")
        self.scalar = scalar.field("Scalars:scalars")
        self._offsets = pa.array(np.arange(rows_max + 1, dtype=np.int32))  # one value per row
        self._fields: list[pa.Field] = []
        self._arrays: list[pa.Array] = []
        self._named: dict[tuple[str, str], pa.Field] = {}  # (entity, component) -> its field, built once

    def start(self, t: np.ndarray) -> None:
        self._fields = [self.time_field]
        self._arrays = [pa.array(_time_ns(t), type=pa.duration("ns"))]

    def add(self, entity: str, template: pa.Field, values: np.ndarray) -> None:
        """values: (n,) or (n, k) scalars, k component values per row."""
        n = len(values)
        width = 1 if values.ndim == 1 else values.shape[1]
        inner = pa.array(np.ascontiguousarray(values).reshape(-1), type=template.type.value_type)
        offsets = self._offsets[:n + 1] if width == 1 else pa.array(np.arange(n + 1, dtype=np.int32) * width)
        self._append(entity, template, pa.ListArray.from_arrays(offsets, inner, type=template.type))

    def add_vectors(self, entities: list[str], template: pa.Field, values: np.ndarray) -> None:
        """values: (n, m, k): for each of the m entities, one k-vector per row. One float32 conversion
        and one Arrow array for all of them, sliced per entity (~4 µs a column instead of ~25)."""
        n, m, k = values.shape
        flat = np.ascontiguousarray(values.transpose(1, 0, 2), dtype=np.float32).reshape(-1)
        vectors = pa.FixedSizeListArray.from_arrays(pa.array(flat), type=template.type.value_type)
        offsets = self._offsets[:n + 1]
        for j, entity in enumerate(entities):
            self._append(entity, template, pa.ListArray.from_arrays(offsets, vectors.slice(j * n, n),
                                                                    type=template.type))

    def _append(self, entity: str, template: pa.Field, column: pa.Array) -> None:
        self._arrays.append(column)
        key = (entity, template.name)
        field = self._named.get(key)
        if field is None:  # the same field for every chunk: built once (with_metadata costs ~20 us)
            meta = {**template.metadata, b"rerun:entity_path": entity.encode()}
            field = self._named[key] = template.with_name(f"{entity}:{template.name}").with_metadata(meta)
        self._fields.append(field)

    def batch(self) -> pa.RecordBatch:
        return pa.RecordBatch.from_arrays(self._arrays, schema=pa.schema(self._fields))


class _RerunWriter:
    def __init__(self, path: Path, name: str, layout: _Layout, rows_max: int):
        self._layout = layout
        # A fresh recording id: the default one is shared by every stream of the process.
        self._stream = rr.RecordingStream(application_id=name, recording_id=uuid.uuid4())
        self._stream.save(path, default_blueprint=_blueprint(layout))
        self._bodies = [_entity("world", b) for b in layout.bodies]
        self._series = _series(layout)
        self._columns = _ArrowColumns(rows_max)
        self._log_static()

    def _log_static(self) -> None:
        st, lay = self._stream, self._layout
        st.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        moving = set(lay.moving.tolist())
        for b in range(1, len(lay.bodies)):
            if b not in moving:   # welded to the world: one static pose is the whole story
                p = lay.fixed_pose[b]
                st.log(self._bodies[b], rr.Transform3D(translation=p[:3], quaternion=_xyzw(p[3:])),
                       static=True)
        for g in lay.geoms:
            path = f"{self._bodies[g.body]}/{rr.escape_entity_path_part(g.name)}"
            st.log(path, rr.Transform3D(translation=g.pos, quaternion=_xyzw(g.quat)),
                   _rerun_shape(g), static=True)
        for series in self._series:  # the lines' names, once: the rows carry only the values
            st.log(series.entity, rr.SeriesLines(names=series.names), static=True)

    def write(self, c: _Samples) -> None:
        cols = self._columns
        cols.start(c.t)
        moving = self._layout.moving
        bodies = [self._bodies[b] for b in moving]
        cols.add_vectors(bodies, cols.translation, c.xpos[:, moving])
        cols.add_vectors(bodies, cols.quaternion, _xyzw(c.xquat[:, moving]))
        sources = {"scalars": c.s, "position": c.q, "velocity": c.qd, "effort": c.tau}
        for series in self._series:
            cols.add(series.entity, cols.scalar, sources[series.source][:, series.columns])
        self._stream.send_record_batch(cols.batch(), index="sim_time")
        self._stream.flush()  # into the file now: what a SIGKILL leaves behind

    def close(self) -> None:
        try:
            self._stream.flush()
        finally:
            self._stream.disconnect()   # writes the rrd footer


@dataclass(frozen=True)
class _Series:
    """One Rerun entity of plot lines: the scalars that share a parent path ('sensors/knee_angle'
    is line 'knee_angle' of `/plots/sensors`), or one joint quantity of every joint
    (`/plots/joints/position`, a line per joint). Rerun's cost is per entity and batch (~0.1 ms),
    not per value: an entity per scalar made the per-second batch cost 15-30 ms on COMAN."""
    entity: str
    names: list[str]
    source: str                    # "scalars", or the joint quantity: "position", "velocity", "effort"
    columns: np.ndarray            # columns of that source, in the order of `names`


def _series(layout: _Layout) -> list[_Series]:
    parents: dict[str, list[int]] = {}
    for i, name in enumerate(layout.scalars):
        parents.setdefault(name.rsplit("/", 1)[0] if "/" in name else name, []).append(i)
    out = [_Series(_entity("plots", *parent.split("/")), [layout.scalars[i].rsplit("/", 1)[-1] for i in cols],
                   "scalars", np.array(cols, dtype=int)) for parent, cols in parents.items()]
    if layout.joints:
        every = np.arange(len(layout.joints))
        out += [_Series(_entity("plots", "joints", leaf), list(layout.joints), leaf, every)
                for leaf in ("position", "velocity", "effort")]
    entities = [series.entity for series in out]
    if len(set(entities)) < len(entities):  # a scalar group under "joints/position/": one entity, two sources
        clash = sorted({e for e in entities if entities.count(e) > 1})
        raise ValueError(f"scalar names would share the joints' plot entities: {', '.join(clash)}")
    return out


def _blueprint(layout: _Layout) -> rrb.Blueprint:
    """3D scene beside one time-series tab per scalar group."""
    groups = sorted({n.split("/", 1)[0] for n in layout.scalars} | ({"joints"} if layout.joints else set()))
    views = [rrb.Spatial3DView(origin="world", name="scene")]
    if groups:
        views.append(rrb.Tabs(*[rrb.TimeSeriesView(origin=f"plots/{g}", name=g) for g in groups]))
    return rrb.Blueprint(rrb.Horizontal(*views), collapse_panels=False)


def _frame_transforms(layout: _Layout, c: _Samples, t_ns: np.ndarray) -> list[bytes]:
    """foxglove.FrameTransforms: world -> every body, per row."""
    bodies = slice(1, len(layout.bodies))
    return protobuf.frame_transforms(t_ns, c.xpos[:, bodies], _xyzw(c.xquat[:, bodies]), "world",
                                     layout.packed_bodies)


def _joint_states(layout: _Layout, c: _Samples, t_ns: np.ndarray) -> list[bytes]:
    """foxglove.JointStates: name, position, velocity, effort of every hinge/slide joint."""
    return protobuf.joint_states(t_ns, c.q, c.qd, c.tau, layout.packed_joints)


# ---------------------------------------------------------------------------------------------
# JSON scalar groups
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _JsonGroup:
    """Topic `/<group>`: the scalars 'group/a/b' as nested JSON {"a": {"b": v}} (Foxglove message
    paths address nested keys as `/group.a.b`; a '/' inside a key could not be addressed)."""
    topic: str
    columns: list[int]             # scalar columns, in the order they appear in the text
    text: list[str]                # JSON text around the values: text[k] precedes value k
    schema: dict


def _json_groups(names: Sequence[str]) -> list[_JsonGroup]:
    trees: dict[str, dict] = {}
    for i, name in enumerate(names):
        group, *rest = name.split("/")
        node = trees.setdefault(group, {})
        path = rest or ["value"]
        for part in path[:-1]:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise ValueError(f"scalar name {name!r} nests under another scalar")
        if path[-1] in node:
            raise ValueError(f"scalar name {name!r} collides with another scalar")
        node[path[-1]] = i
    return [_json_group(g, tree) for g, tree in trees.items()]


def _json_group(group: str, tree: dict) -> _JsonGroup:
    columns: list[int] = []
    text = [""]

    def render(node: dict) -> dict:
        props = {}
        text[-1] += "{"
        for n, (key, val) in enumerate(node.items()):
            text[-1] += ("," if n else "") + json.dumps(key) + ":"
            if isinstance(val, dict):
                props[key] = {"type": "object", "properties": render(val)}
            else:
                columns.append(val)
                text.append("")
                props[key] = {"type": ["number", "null"]}
        text[-1] += "}"
        return props

    schema = {"title": f"leg_testbench.{group}", "type": "object", "properties": render(tree)}
    return _JsonGroup(f"/{group}", columns, text, schema)


class _JsonRows:
    """Every group's JSON object for every row of a chunk, formatted by Arrow in C++ (shortest
    round-trip, ~3x faster than Python's float repr) in a handful of Arrow calls for the whole chunk:
    one cast of all values to text, one `take` that lays each object's text pieces and numbers side
    by side, one `binary_join`. (An Arrow call costs ~30 µs whatever its size: a cast and a join per
    column cost ~0.4 ms a chunk on COMAN's 169 scalars.) Non-finite values become null: JSON has no NaN.
    """

    def __init__(self, groups: list[_JsonGroup], rows_max: int):
        self.columns = np.array([c for g in groups for c in g.columns], dtype=int)
        texts = [t for g in groups for t in g.text]
        self._texts = pa.array(texts, type=pa.string())
        width = len(self.columns)  # numbers per row; number k of row i is element T + i * width + k
        pattern, is_number, lengths = [], [], []
        text_at, number_at = 0, len(texts)
        for g in groups:
            for k in range(len(g.columns)):
                pattern += [text_at + k, number_at + k]
                is_number += [0, 1]
            pattern.append(text_at + len(g.columns))
            is_number.append(0)
            lengths.append(2 * len(g.columns) + 1)
            text_at += len(g.text)
            number_at += len(g.columns)
        rows = np.arange(rows_max)[:, None]
        self._take = (np.array(pattern)[None, :] + rows * width * np.array(is_number)[None, :]).reshape(-1)
        self._per_row = len(pattern)
        self._offsets = np.concatenate([[0], np.cumsum(np.tile(lengths, rows_max))]).astype(np.int32)
        self._groups = len(groups)

    def messages(self, values: np.ndarray) -> list[list[bytes]]:
        """values: (n, nscalar) -> per group, its n messages."""
        n, g = len(values), self._groups
        if not g or not n:
            return [[] for _ in range(g)]
        chosen = values[:, self.columns]
        numbers = pa.array(chosen.reshape(-1))
        text = pc.cast(numbers, pa.string())
        if not np.isfinite(chosen).all():
            text = pc.if_else(pc.is_finite(numbers), text, "null")
        pieces = pc.take(pa.concat_arrays([self._texts, text]), pa.array(self._take[:n * self._per_row]))
        joined = pc.binary_join(pa.ListArray.from_arrays(pa.array(self._offsets[:n * g + 1]), pieces), "")
        ends = np.frombuffer(joined.buffers()[1], dtype=np.int32)[joined.offset:joined.offset + n * g + 1]
        raw = joined.buffers()[2].to_pybytes()
        bounds = ends.tolist()
        return [[raw[bounds[i * g + k]:bounds[i * g + k + 1]] for i in range(n)] for k in range(g)]


# ---------------------------------------------------------------------------------------------
# MCAP writer
# ---------------------------------------------------------------------------------------------
def _pose(pos: np.ndarray, wxyz: np.ndarray):
    return Pose(position=Vector3(x=float(pos[0]), y=float(pos[1]), z=float(pos[2])),
                orientation=Quaternion(x=float(wxyz[1]), y=float(wxyz[2]), z=float(wxyz[3]),
                                       w=float(wxyz[0])))


def _foxglove_primitives(g: _Geom) -> dict[str, list]:
    """SceneEntity primitives for a geom, keyed by the SceneEntity field they go in."""
    color = Color(r=float(g.rgba[0]), g=float(g.rgba[1]), b=float(g.rgba[2]), a=float(g.rgba[3]))
    s, pose = g.size, _pose(g.pos, g.quat)

    def vec(x: float, y: float, z: float) -> Vector3:
        return Vector3(x=float(x), y=float(y), z=float(z))

    if g.kind == _G.mjGEOM_BOX:
        return {"cubes": [CubePrimitive(pose=pose, size=vec(*(2 * s)), color=color)]}
    if g.kind == _G.mjGEOM_PLANE:
        hx, hy = (s[0] or _PLANE_HALF), (s[1] or _PLANE_HALF)
        slab = _pose(g.pos + _rotate(g.quat, [0, 0, -_PLANE_THICK / 2]), g.quat)
        return {"cubes": [CubePrimitive(pose=slab, size=vec(2 * hx, 2 * hy, _PLANE_THICK), color=color)]}
    if g.kind == _G.mjGEOM_SPHERE:
        return {"spheres": [SpherePrimitive(pose=pose, size=vec(*[2 * s[0]] * 3), color=color)]}
    if g.kind == _G.mjGEOM_ELLIPSOID:
        return {"spheres": [SpherePrimitive(pose=pose, size=vec(*(2 * s)), color=color)]}
    if g.kind in (_G.mjGEOM_CYLINDER, _G.mjGEOM_CAPSULE):
        # top/bottom_scale default to 0 in the Python constructor (a cone): set them.
        out = {"cylinders": [CylinderPrimitive(pose=pose, size=vec(2 * s[0], 2 * s[0], 2 * s[1]),
                                               bottom_scale=1.0, top_scale=1.0, color=color)]}
        if g.kind == _G.mjGEOM_CAPSULE:   # no capsule primitive: cylinder + two end spheres
            out["spheres"] = [SpherePrimitive(pose=_pose(g.pos + _rotate(g.quat, [0, 0, z]), g.quat),
                                              size=vec(*[2 * s[0]] * 3), color=color)
                              for z in (-s[1], s[1])]
        return out
    points = [Point3(x=float(x), y=float(y), z=float(z)) for x, y, z in g.vertices.tolist()]
    return {"triangles": [TriangleListPrimitive(pose=pose, points=points, color=color,
                                                indices=g.faces.reshape(-1).tolist())]}


def _rotate(wxyz: np.ndarray, v: Sequence[float]) -> np.ndarray:
    out = np.zeros(3)
    mujoco.mju_rotVecQuat(out, np.asarray(v, dtype=float), np.asarray(wxyz, dtype=float))
    return out


class _McapWriter:
    def __init__(self, path: Path, layout: _Layout, rows_max: int):
        self._layout = layout
        self._ctx = foxglove.Context()   # own context: recorders in one process stay apart
        # zstd inline (compression_threads=0): measured faster than worker threads competing with
        # the simulation on a 2-core machine, same file size. Level 1, not the default 3: on COMAN's
        # chunks 20 % less CPU and a file no larger (1.38 against 1.50 kB a sample; lz4 2.7 kB).
        options = MCAPWriteOptions(compression=MCAPCompression.Zstd, compression_level=1, compression_threads=0)
        self._writer = foxglove.open_mcap(path, allow_overwrite=True, context=self._ctx,
                                          writer_options=options)
        self._scene = SceneUpdateChannel("/scene", context=self._ctx)
        self._tf = foxglove.Channel("/tf", schema=FrameTransforms.get_schema(),
                                    message_encoding="protobuf", context=self._ctx)
        self._joints = foxglove.Channel("/joint_states", schema=JointStates.get_schema(),
                                        message_encoding="protobuf", context=self._ctx)
        self._groups = _json_groups(layout.scalars)
        self._json = [foxglove.Channel(g.topic, schema=g.schema, message_encoding="json",
                                       context=self._ctx) for g in self._groups]
        self._json_rows = _JsonRows(self._groups, rows_max)
        self._log_scene()

    def _log_scene(self) -> None:
        lay = self._layout
        per_body: dict[int, dict[str, list]] = {}
        for g in lay.geoms:
            fields = per_body.setdefault(g.body, {})
            for key, prims in _foxglove_primitives(g).items():
                fields.setdefault(key, []).extend(prims)
        # frame_locked: the entity follows its frame as /tf moves it.
        entities = [SceneEntity(frame_id=lay.bodies[b], id=lay.bodies[b], frame_locked=True, **f)
                    for b, f in sorted(per_body.items())]
        self._scene.log(SceneUpdate(entities=entities), log_time=0)

    def write(self, c: _Samples) -> None:
        t_ns = _time_ns(c.t)
        batches = [(self._tf, _frame_transforms(self._layout, c, t_ns)),
                   (self._joints, _joint_states(self._layout, c, t_ns))]
        batches += list(zip(self._json, self._json_rows.messages(c.s)))
        stamps = t_ns.tolist()
        for channel, msgs in batches:
            log = channel.base.log   # the encoded bytes go straight to the SDK's native channel
            for msg, ts in zip(msgs, stamps):
                log(msg, ts)
        self._writer.flush()  # finish the MCAP chunk: complete and readable should the process be killed

    def close(self) -> None:
        self._writer.close()


# ---------------------------------------------------------------------------------------------
# The recorder
# ---------------------------------------------------------------------------------------------
@contextmanager
def _signals_held():
    """Hold SIGINT and SIGTERM while a batch is written; they arrive, to the run's own handlers, after
    it. Python handlers, not a signal mask: the writers' threads (Rerun's, Foxglove's) do not block the
    signals, so the kernel may hand a process-directed signal to one of them, and Python then raises in
    the main thread mid-batch anyway."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending: list[int] = []
    previous = {}
    for signum in (signal.SIGINT, signal.SIGTERM):
        handler = signal.getsignal(signum)
        if handler is not None:  # None: a handler installed outside Python, left as it is
            previous[signum] = signal.signal(signum, lambda n, _frame: pending.append(n))
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        for signum in pending:
            signal.raise_signal(signum)


@njit(cache=True)
def _sample_kernel(t, scalars, clock, period, slack, samples, count, chunk, buf_t, buf_xpos, buf_xquat,
                   buf_qpos, buf_qvel, buf_qfrc, buf_s, xpos, xquat, qpos, qvel, qfrc):
    """Recorder.due and Recorder.sample (the same arithmetic) in the compiled loop: True when the
    buffers now hold a whole chunk."""
    if t < clock[1] - slack * period:
        return False
    if math.isnan(clock[0]):
        clock[0] = t
    k = math.floor((t - clock[0]) / period + slack) + 1
    clock[1] = clock[0] + k * period
    i = count[0]
    buf_t[i] = t
    buf_xpos[i] = xpos
    buf_xquat[i] = xquat
    buf_qpos[i] = qpos
    buf_qvel[i] = qvel
    buf_qfrc[i] = qfrc
    buf_s[i] = scalars
    count[0] = i + 1
    samples[0] += 1
    return i + 1 == chunk


class Recorder:
    """Decimated, batched recording of a MuJoCo run to ``recording.rrd`` and ``recording.mcap``.

    Use: ``open(model, names)`` once; per step ``if rec.due(t): rec.sample(t, data, scalars)``;
    ``close()`` in ``finally``. `due` is a pure query; `sample` advances the schedule.
    """

    def __init__(self, out_dir: str | Path, *, rerun: bool = True, mcap: bool = True,
                 rate_hz: float = 100.0, name: str = "leg_testbench", chunk: int | None = None):
        if chunk is None:  # one second of simulated time per flush
            chunk = max(1, int(round(rate_hz)))
        if rate_hz <= 0 or chunk < 1:
            raise ValueError(f"rate_hz must be > 0 and chunk >= 1, got {rate_hz}, {chunk}")
        self.out_dir = Path(out_dir)
        self.rate_hz = float(rate_hz)
        self.name = name
        self.chunk = int(chunk)
        self._enabled = {"rrd": rerun, "mcap": mcap}
        self._period = 1.0 / self.rate_hz
        # the schedule, in an array that the compiled loop shares: the first sample's time (the grid's
        # origin; NaN before it) and the next sample's; then the samples taken
        self._clock = np.array([math.nan, -math.inf])
        self._samples = np.zeros(1, dtype=np.int64)
        self._writers: list[_RerunWriter | _McapWriter] = []
        self._buf: _Buffer | None = None
        self._layout: _Layout | None = None
        self._closed = False

    @property
    def paths(self) -> dict[str, Path]:
        files = {"rrd": "recording.rrd", "mcap": "recording.mcap"}
        return {k: self.out_dir / f for k, f in files.items() if self._enabled[k]}

    def open(self, model: mujoco.MjModel, scalar_names: Sequence[str]) -> None:
        """Log the scene once and allocate the buffers. `scalar_names` are '/'-separated, SI units."""
        if self._layout is not None:
            raise RuntimeError("Recorder.open() called twice")
        lay = _layout(model, scalar_names)
        self._layout = lay
        if not any(self._enabled.values()):
            return
        self.out_dir.mkdir(parents=True, exist_ok=True)
        try:
            if self._enabled["rrd"]:
                self._writers.append(_RerunWriter(self.paths["rrd"], self.name, lay, self.chunk))
            if self._enabled["mcap"]:
                self._writers.append(_McapWriter(self.paths["mcap"], lay, self.chunk))
        except BaseException:
            self._close_writers()
            raise
        self._buf = _Buffer(self.chunk, model, len(lay.scalars))

    def due(self, t: float) -> bool:
        """True when a sample is due at sim time `t` (decimation to rate_hz; True before the first)."""
        return t >= self._clock[1] - _SLACK * self._period

    def due_time(self) -> float:
        """The earliest sim time at which :meth:`due` is True (the compiled loop stops there)."""
        return self._clock[1] - _SLACK * self._period

    def sample(self, t: float, data: mujoco.MjData, scalars: np.ndarray) -> None:
        """Copy one sample into the buffers; flush a full chunk to the writers."""
        clock = self._clock
        if math.isnan(clock[0]):
            clock[0] = t
        # On a fixed grid from the first sample, so the rate does not drift with dt.
        k = math.floor((t - clock[0]) / self._period + _SLACK) + 1
        clock[1] = clock[0] + k * self._period
        buf = self._buf
        if buf is not None:  # None: no writer enabled (or not opened), keep the schedule only
            buf.put(t, data, scalars)
        self._samples[0] += 1
        self.flush_if_full()

    @property
    def n_samples(self) -> int:
        return int(self._samples[0])

    def flush_if_full(self) -> None:
        """Flush when the buffer holds a whole chunk (the compiled loop fills it, then hands back)."""
        if self._buf is not None and self._buf.n == self.chunk:
            self.flush()

    def compiled(self, data: mujoco.MjData):
        """The compiled loop's form of ``due`` and ``sample``: a Call ``fn(t, scalars, *args)`` that
        takes a due sample into the buffers and is True when they hold a whole chunk (the loop then
        hands back and Python flushes); None when nothing is buffered (no writer, not opened)."""
        from .compiled import Call

        buf = self._buf
        if buf is None:
            return None
        return Call(_sample_kernel, (self._clock, self._period, _SLACK, self._samples, buf.count, self.chunk,
                                     buf.t, buf.xpos, buf.xquat, buf.qpos, buf.qvel, buf.qfrc, buf.s,
                                     data.xpos, data.xquat, data.qpos, data.qvel, data.qfrc_actuator))

    def flush(self) -> None:
        """Hand the buffered samples to the writers. When the files cannot grow by another batch (a
        full disk, a file-size limit), the run stops here with status ``write_failed``: the native
        writers would otherwise only print an error per message and go on."""
        buf = self._buf
        if buf is None or buf.n == 0 or self.write_failure is not None:
            return
        problem = self._no_room()
        if problem is not None:
            self.write_failure = problem
            buf.take(self._layout)  # dropped: there is no room for it
            from .errors import SimulationFailed

            raise SimulationFailed("write_failed", problem)
        # A SIGINT/SIGTERM between emptying the buffer and the last write would lose the batch
        # (the run's close() then finds nothing to flush): it waits until the batch is written.
        with _signals_held():
            samples = buf.take(self._layout)
            for w in self._writers:
                w.write(samples)

    write_failure: str | None = None
    _sizes: dict[str, int] | None = None

    def _no_room(self) -> str | None:
        """Why another batch would not fit (free space, RLIMIT_FSIZE), or None."""
        import resource

        sizes = {k: (p.stat().st_size if p.exists() else 0) for k, p in self.paths.items()}
        previous = self._sizes or {k: 0 for k in sizes}
        self._sizes = sizes
        growth = max([sizes[k] - previous.get(k, 0) for k in sizes] + [1 << 16])  # bytes per batch, >= 64 KiB
        try:
            stat = os.statvfs(self.out_dir)
            free = stat.f_bavail * stat.f_frsize
        except OSError:
            free = None
        if free is not None and free < 2 * growth * len(sizes):
            return f"{self.out_dir}: only {free / 2**20:.1f} MiB free on the disk; the recording stopped here"
        limit = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
        if limit != resource.RLIM_INFINITY and max(sizes.values(), default=0) + 2 * growth > limit:
            return (f"{self.out_dir}: the recordings reach the file-size limit ({limit / 2**20:.1f} MiB, "
                    f"ulimit -f); the recording stopped here")
        return None

    def close(self) -> None:
        """Flush and close both files. Idempotent; safe after an exception mid-run."""
        if self._closed:
            return
        self._closed = True
        try:
            if self.write_failure is None:
                self.flush()
        finally:
            self._close_writers()

    def _close_writers(self) -> None:
        errors = []
        for w in self._writers:
            try:
                w.close()
            except Exception as exc:   # close the other file anyway
                errors.append(exc)
        self._writers = []
        self._buf = None
        if errors:
            raise errors[0]

    def __enter__(self) -> "Recorder":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
