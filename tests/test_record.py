"""Recorder: both files readable, counts follow the decimation, values round-trip exactly."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest
from mcap.reader import make_reader

from leg_testbench.record import Recorder, _frame_transforms, _json_groups, _layout, _Samples

DT = 0.001
XML = f"""
<mujoco>
  <option timestep="{DT}"/>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 0.1" rgba=".8 .8 .8 1"/>
    <body name="base" pos="0 0 1.5">
      <geom name="post" type="box" size=".05 .05 .05"/>
      <body name="upper">
        <joint name="hip" type="hinge" axis="0 1 0"/>
        <geom name="thigh" type="capsule" fromto="0 0 0 0 0 -.4" size=".03"/>
        <body name="lower" pos="0 0 -.4">
          <joint name="knee" type="hinge" axis="0 1 0"/>
          <geom name="shank" type="capsule" fromto="0 0 0 .3 0 -.3" size=".02"/>
          <geom name="foot" type="sphere" pos=".3 0 -.3" size=".05" rgba="1 0 0 1"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator><motor name="hip" joint="hip"/><motor name="knee" joint="knee"/></actuator>
</mujoco>
"""
SCALARS = ["sensors/hip_angle", "sensors/knee_angle", "commands/knee_torque",
           "controller/knee_reference", "grf/right/fz"]
PROBE = 37          # sample index whose values are checked after the round trip


class Boom(RuntimeError):
    pass


def simulate(rec: Recorder, duration: float = 1.0, fail_at: float | None = None) -> list[dict]:
    """Step the pendulum, recording as the runner does; returns what each sample was given."""
    model = mujoco.MjModel.from_xml_string(XML)
    data = mujoco.MjData(model)
    data.qpos[:] = [0.6, -0.3]
    rec.open(model, SCALARS)
    given: list[dict] = []
    scalars = np.zeros(len(SCALARS))
    try:
        for _ in range(int(round(duration / DT)) + 1):
            if fail_at is not None and data.time >= fail_at:
                raise Boom("mid-run failure")
            data.ctrl[:] = [0.0, -2.0 * data.qpos[1]]
            if rec.due(data.time):
                scalars[:] = [data.qpos[0], data.qpos[1], data.ctrl[1], 0.1 * data.time,
                              np.sin(data.time)]
                rec.sample(data.time, data, scalars)
                given.append({"t": data.time, "s": scalars.copy(), "xpos": data.xpos.copy(),
                              "xquat": data.xquat.copy(), "qpos": data.qpos.copy(),
                              "qvel": data.qvel.copy(), "effort": data.qfrc_actuator.copy()})
            mujoco.mj_step(model, data)
    finally:
        rec.close()
    return given


def rerun_exe() -> str:
    exe = Path(sys.executable).with_name("rerun")
    return str(exe) if exe.exists() else (shutil.which("rerun") or pytest.skip("no rerun CLI"))


def rrd_verify(path: Path) -> int:
    return subprocess.run([rerun_exe(), "rrd", "verify", str(path)], capture_output=True).returncode


def rrd_rows(path: Path) -> dict[str, list]:
    """Entity path -> its chunks, read back with Rerun's own reader."""
    from rerun.chunk import RrdReader

    out: dict[str, list] = {}
    for chunk in RrdReader(str(path)).store().stream().collect().stream():
        out.setdefault(chunk.entity_path, []).append(chunk)
    return out


def mcap_messages(path: Path) -> dict[str, list]:
    out: dict[str, list] = {}
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(log_time_order=True):
            out.setdefault(channel.topic, []).append((schema, message))
    return out


def protobuf_class(schema):
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    pool = descriptor_pool.DescriptorPool()
    for file in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
        pool.Add(file)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    rec = Recorder(tmp_path_factory.mktemp("rec"), rate_hz=100, chunk=40)  # 2 full chunks + rest
    given = simulate(rec)
    return rec, given, mcap_messages(rec.paths["mcap"])


def test_decimation_counts(tmp_path):
    # 1.0 s at dt=0.001, sampled at t=0: floor(1.0 * rate) + 1 samples.
    for rate, expected in ((100, 101), (50, 51), (1000, 1001)):
        rec = Recorder(tmp_path / "none", rerun=False, mcap=False, rate_hz=rate)
        assert len(simulate(rec)) == expected == rec.n_samples
    assert not (tmp_path / "none").exists()      # both writers off: nothing stored


def test_rrd_verifies_with_bodies_geometry_and_timeline(run):
    rec, given, _ = run
    assert rrd_verify(rec.paths["rrd"]) == 0
    rows = rrd_rows(rec.paths["rrd"])
    for body in ("upper", "lower"):           # moving bodies: one pose per sample on sim_time
        chunks = rows[f"/world/{body}"]
        assert all(c.timeline_names == ["sim_time"] for c in chunks)
        assert sum(c.num_rows for c in chunks) == rec.n_samples == 101
    (base,) = rows["/world/base"]       # welded to the world: one static pose
    assert base.is_static
    assert base.to_record_batch().column("Transform3D:translation").to_pylist() == [[[0, 0, 1.5]]]
    for geom in ("world/floor", "base/post", "upper/thigh", "lower/shank", "lower/foot"):
        assert f"/world/{geom}" in rows
    meta = rows["/world/lower"][0].to_record_batch().schema.field("Transform3D:translation").metadata
    assert meta[b"rerun:component_type"] == b"rerun.components.Translation3D"
    knee = series_values(rows["/plots/sensors"], "knee_angle")
    assert len(knee) == 101 and knee[PROBE] == given[PROBE]["s"][1]
    pos = series_values(rows["/plots/joints/position"], "knee")
    assert pos[PROBE] == given[PROBE]["qpos"][1]
    assert series_values(rows["/plots/joints/effort"], "hip")[PROBE] == given[PROBE]["effort"][0]
    # one entity per scalar group, not per scalar: every line of a group is named once, statically
    (names,) = [c for c in rows["/plots/grf/right"] if c.is_static]
    assert names.to_record_batch().column("SeriesLines:names").to_pylist() == [["fz"]]


def series_values(chunks, name: str) -> list[float]:
    """Line `name` of a plot entity (its static SeriesLines names the lines), ordered by sim_time."""
    (static,) = [c for c in chunks if c.is_static]
    k = static.to_record_batch().column("SeriesLines:names").to_pylist()[0].index(name)
    pairs = []
    for c in chunks:
        if c.is_static:
            continue
        rb = c.to_record_batch()
        pairs += zip(rb.column("sim_time").cast("int64").to_pylist(),
                     [v[k] for v in rb.column("Scalars:scalars").to_pylist()])
    return [v for _, v in sorted(pairs)]


def test_mcap_counts_and_json_values(run):
    rec, given, msgs = run
    n = rec.n_samples
    assert n == 101
    assert len(msgs["/scene"]) == 1
    assert len(msgs["/tf"]) == len(msgs["/joint_states"]) == n
    assert {t: len(msgs[t]) for t in ("/sensors", "/commands", "/controller", "/grf")} == \
        dict.fromkeys(("/sensors", "/commands", "/controller", "/grf"), n)
    schema, m = msgs["/grf"][PROBE]
    assert schema.encoding == "jsonschema" and m.log_time == round(given[PROBE]["t"] * 1e9)
    assert json.loads(m.data) == {"right": {"fz": given[PROBE]["s"][4]}}
    assert json.loads(msgs["/sensors"][PROBE][1].data)["knee_angle"] == given[PROBE]["s"][1]


def test_tf_and_joint_states_decode_to_the_sampled_state(run):
    rec, given, msgs = run
    schema, m = msgs["/tf"][PROBE]
    assert (schema.name, schema.encoding) == ("foxglove.FrameTransforms", "protobuf")
    tf = protobuf_class(schema).FromString(m.data)
    g = given[PROBE]
    t_ns = round(g["t"] * 1e9)
    assert [x.child_frame_id for x in tf.transforms] == ["base", "upper", "lower"]
    for body, x in enumerate(tf.transforms, start=1):
        assert x.parent_frame_id == "world"
        assert x.timestamp.seconds * 10**9 + x.timestamp.nanos == t_ns
        assert [x.translation.x, x.translation.y, x.translation.z] == g["xpos"][body].tolist()
        w, qx, qy, qz = g["xquat"][body].tolist()
        assert [x.rotation.x, x.rotation.y, x.rotation.z, x.rotation.w] == [qx, qy, qz, w]
    # every sample: the timestamp varints change width within the run (0, 10 ms, 0.3 s, 1 s)
    decode = protobuf_class(schema).FromString
    for sample, (_, msg) in zip(given, msgs["/tf"], strict=True):
        lower = decode(msg.data).transforms[2]
        stamp = lower.timestamp.seconds * 10**9 + lower.timestamp.nanos
        assert stamp == msg.log_time == round(sample["t"] * 1e9)
        assert lower.translation.z == sample["xpos"][3][2]
    schema, m = msgs["/joint_states"][PROBE]
    js = protobuf_class(schema).FromString(m.data)
    assert [j.name for j in js.joints] == ["hip", "knee"]
    assert [j.position for j in js.joints] == g["qpos"].tolist()
    assert [j.velocity for j in js.joints] == g["qvel"].tolist()
    assert [j.effort for j in js.joints] == g["effort"].tolist()
    assert js.joints[1].effort != 0.0


def test_scene_entities_match_tf_frames(run):
    _, _, msgs = run
    schema, m = msgs["/scene"][0]
    scene = protobuf_class(schema).FromString(m.data)
    frames = {e.frame_id: e for e in scene.entities}
    assert set(frames) == {"world", "base", "upper", "lower"}    # every /tf child + the floor
    assert all(e.frame_locked for e in scene.entities)
    lower = frames["lower"]            # capsule = cylinder + 2 spheres, plus the sphere foot
    assert len(lower.cylinders) == 1 and len(lower.spheres) == 3
    assert lower.cylinders[0].size.z == pytest.approx(np.hypot(0.3, 0.3))
    assert lower.cylinders[0].top_scale == 1.0
    assert frames["base"].cubes[0].size.x == pytest.approx(0.1)


def test_close_after_exception_leaves_both_files_readable(tmp_path):
    rec = Recorder(tmp_path, rate_hz=100, chunk=40)
    with pytest.raises(Boom):
        simulate(rec, fail_at=0.5)
    rec.close()                        # idempotent: the runner may close again
    assert rec.n_samples == 50         # t = 0.00 ... 0.49
    assert rrd_verify(rec.paths["rrd"]) == 0
    msgs = mcap_messages(rec.paths["mcap"])
    assert len(msgs["/tf"]) == len(msgs["/joint_states"]) == 50
    assert msgs["/tf"][-1][1].log_time == 490_000_000


@pytest.mark.parametrize("rerun, mcap", [(True, False), (False, True)])
def test_one_writer_only(tmp_path, rerun, mcap):
    rec = Recorder(tmp_path, rerun=rerun, mcap=mcap, rate_hz=50)
    simulate(rec, duration=0.2)
    assert sorted(rec.paths) == (["rrd"] if rerun else ["mcap"])
    assert sorted(p.name for p in tmp_path.iterdir()) == \
        (["recording.rrd"] if rerun else ["recording.mcap"])
    if mcap:
        assert len(mcap_messages(rec.paths["mcap"])["/tf"]) == rec.n_samples == 11


def test_two_recorders_in_one_process_stay_apart(tmp_path):
    model = mujoco.MjModel.from_xml_string(XML)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    a, b = Recorder(tmp_path / "a"), Recorder(tmp_path / "b")
    a.open(model, ["sensors/x"])
    b.open(model, ["grf/fz"])
    for k in range(3):
        a.sample(k * 0.01, data, np.array([1.0]))
    b.sample(0.0, data, np.array([2.0]))
    a.close(), b.close()
    ma, mb = mcap_messages(a.paths["mcap"]), mcap_messages(b.paths["mcap"])
    assert (len(ma["/tf"]), len(mb["/tf"])) == (3, 1)
    assert "/grf" not in ma and "/sensors" not in mb


def test_json_rows_turn_non_finite_values_into_null(tmp_path):
    model = mujoco.MjModel.from_xml_string(XML)
    data = mujoco.MjData(model)
    rec = Recorder(tmp_path, rerun=False)
    rec.open(model, ["controller/a", "controller/b"])
    rec.sample(0.0, data, np.array([np.nan, 1.5]))
    rec.close()
    ((_, m),) = mcap_messages(rec.paths["mcap"])["/controller"]
    assert json.loads(m.data) == {"a": None, "b": 1.5}


def test_scalar_names_that_nest_under_a_scalar_are_refused():
    with pytest.raises(ValueError, match="grf/right"):
        _json_groups(["grf/right", "grf/right/fz"])


def test_timestamps_of_any_size_encode_exactly():
    # varint widths 1..5 bytes for nanos and 1..3 for seconds, all in one batch
    model = mujoco.MjModel.from_xml_string(XML)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    t_ns = np.array([0, 1, 127, 128, 16_384, 2**21, 2**28, 999_999_999, 10**9, 127 * 10**9,
                     128 * 10**9 + 5, 10**5 * 10**9 + 123_456_789], dtype=np.int64)
    n = len(t_ns)
    xpos = np.repeat(data.xpos[None], n, axis=0) + np.arange(n)[:, None, None]
    z = np.zeros((n, 2))
    samples = _Samples(t_ns / 1e9, xpos, np.repeat(data.xquat[None], n, axis=0), z, z, z, z)
    from foxglove.messages import FrameTransforms
    decode = protobuf_class(FrameTransforms.get_schema()).FromString
    for k, msg in enumerate(_frame_transforms(_layout(model, []), samples, t_ns)):
        tf = decode(msg)
        assert [x.timestamp.seconds * 10**9 + x.timestamp.nanos for x in tf.transforms] == [t_ns[k]] * 3
        assert tf.transforms[1].translation.x == xpos[k, 2, 0]


MESHES = """
<mujoco>
  <asset><mesh name="tet" vertex="0 0 0  .1 0 0  0 .1 0  0 0 .1"/></asset>
  <worldbody>
    <body name="b">
      <freejoint/>
      <geom name="tet" type="mesh" mesh="tet"/>
      <geom name="can" type="cylinder" size=".05 .2" pos="0 0 1"/>
      <geom name="egg" type="ellipsoid" size=".1 .2 .3"/>
      <geom name="ghost" type="box" size=".1 .1 .1" rgba="1 1 1 0"/>
      <geom name="collision" type="box" size=".1 .1 .1" group="3"/>
    </body>
  </worldbody>
</mujoco>
"""


def test_meshes_cylinders_ellipsoids_are_drawn_and_hidden_geoms_are_not(tmp_path):
    model = mujoco.MjModel.from_xml_string(MESHES)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    rec = Recorder(tmp_path)
    rec.open(model, [])
    rec.sample(0.0, data, np.zeros(0))
    rec.close()
    rows = rrd_rows(rec.paths["rrd"])
    kinds = {path: {col.split(":")[0] for col in c.to_record_batch().schema.names if ":" in col}
             for path, chunks in rows.items() if path.startswith("/world/b/") for c in chunks}
    assert kinds == {"/world/b/tet": {"Mesh3D", "Transform3D"},
                     "/world/b/can": {"Cylinders3D", "Transform3D"},
                     "/world/b/egg": {"Ellipsoids3D", "Transform3D"}}
    ((schema, m),) = mcap_messages(rec.paths["mcap"])["/scene"]
    (entity,) = protobuf_class(schema).FromString(m.data).entities
    counts = [len(p) for p in (entity.triangles, entity.cylinders, entity.spheres, entity.cubes)]
    assert counts == [1, 1, 1, 0]      # the transparent and the group-3 box are left out
    assert len(entity.triangles[0].indices) == 3 * model.mesh_facenum[0] == 12
    assert [entity.spheres[0].size.x, entity.spheres[0].size.z] == pytest.approx([0.2, 0.6])
    # a free body (no hinge/slide joints) still moves in /tf; /joint_states is empty
    assert len(mcap_messages(rec.paths["mcap"])["/tf"]) == 1


def test_a_signal_while_a_batch_is_taken_loses_no_sample(tmp_path, monkeypatch):
    """SIGINT arriving just after the buffer is emptied for a flush waits until the batch is written:
    the run then closes with every sample in both files (it used to lose the whole batch: a run
    interrupted there ended its recording one batch, 1 s, before it stopped)."""
    import os
    import signal

    from leg_testbench import record

    take = record._Buffer.take
    sent = []

    def take_then_signal(self, layout):
        samples = take(self, layout)
        if not sent:
            sent.append(True)
            os.kill(os.getpid(), signal.SIGINT)  # Python raises KeyboardInterrupt at its next chance
        return samples

    monkeypatch.setattr(record._Buffer, "take", take_then_signal)
    rec = Recorder(tmp_path, rate_hz=100, chunk=40)
    with pytest.raises(KeyboardInterrupt):
        simulate(rec)
    rec.close()
    assert sent and rec.n_samples == 40  # the interrupt came right after the first full batch
    assert rrd_verify(rec.paths["rrd"]) == 0
    msgs = mcap_messages(rec.paths["mcap"])
    assert len(msgs.get("/tf", [])) == len(msgs.get("/joint_states", [])) == 40
    assert msgs["/tf"][-1][1].log_time == 390_000_000


def test_names_longer_than_127_bytes_encode_with_two_byte_lengths():
    """A frame or joint name of 130 bytes needs a two-byte length varint, and so do the messages around it."""
    from foxglove.messages import FrameTransforms, JointStates

    from leg_testbench.record import _joint_states

    long = "thigh_" + "x" * 124
    model = mujoco.MjModel.from_xml_string(
        f"<mujoco><worldbody><body name='{long}'><joint name='{long}_j'/><geom size='.1'/></body>"
        "</worldbody></mujoco>")
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    t_ns = np.array([0, 10**9 + 7], dtype=np.int64)
    q = np.array([[0.25], [-1.5]])
    samples = _Samples(t_ns / 1e9, np.repeat(data.xpos[None], 2, axis=0), np.repeat(data.xquat[None], 2, axis=0),
                       q, 2 * q, 3 * q, np.zeros((2, 0)))
    layout = _layout(model, [])
    tf = [protobuf_class(FrameTransforms.get_schema()).FromString(m)
          for m in _frame_transforms(layout, samples, t_ns)]
    assert [x.transforms[0].child_frame_id for x in tf] == [long, long]
    assert tf[1].transforms[0].timestamp.nanos == 7
    js = [protobuf_class(JointStates.get_schema()).FromString(m) for m in _joint_states(layout, samples, t_ns)]
    assert [(j.joints[0].name, j.joints[0].position, j.joints[0].effort) for j in js] == \
        [(f"{long}_j", 0.25, 0.75), (f"{long}_j", -1.5, -4.5)]


def test_scalars_that_would_share_a_joint_plot_entity_are_refused(tmp_path):
    model = mujoco.MjModel.from_xml_string(XML)
    with pytest.raises(ValueError, match="/plots/joints/position"):
        Recorder(tmp_path, mcap=False).open(model, ["joints/position/knee"])
