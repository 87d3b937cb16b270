"""Instrumented treadmill: belt speed profiles, the belt device (drive + wrap), force plates, split belt.

Model (built by :func:`add_treadmill`, or included as ``models/common/treadmill.xml``)
------------------------------------------------------------------------------------
For each belt ``B`` (``belt`` for a single belt; ``belt_left`` at +y and ``belt_right`` at -y for a
split belt) the model holds, all named ``B`` unless said otherwise:

* body ``B_plate``: the force plate, fixed to the world (no joint). Site ``B_plate`` sits on it at the
  centre of the walking surface, world z = 0, axes aligned with the world; MuJoCo ``force`` and
  ``torque`` sensors ``B_force``/``B_torque`` at that site read the wrench the world exerts on the
  plate assembly. Geom ``B_plate`` is only a picture (contype = conaffinity = 0).
* body ``B``, child of the plate, on slide joint ``B`` along world x; geom ``B``: a box whose TOP face
  is the walking surface at z = 0. The box is ``length + wrap_length`` long, so that while the slide
  position stays in [-wrap_length/2, +wrap_length/2] the flat top covers the whole walking area
  ``x in [x - length/2, x + length/2]``. The slide's ``armature`` carries the reflected inertia of the
  rollers, motor and belt loop; the body mass is the belt strip itself.
* actuator ``B``: a ``velocity`` actuator on the slide (finite gain ``kv``, N·s/m): the belt motor and
  its speed controller. Its ctrl is the slide velocity, i.e. **minus** the belt speed.
* custom numeric ``B_wrap`` = [wrap_length]: how far the device shifts the belt at a wrap.
* contact exclude world <-> ``B``: a scene's floor may overlap the belt box without dragging it.

Conventions
-----------
* Belt speed ``v`` > 0 means the belt top surface moves towards -x (a walker on it walks towards +x
  relative to the belt). Speeds in m/s, times in s.
* :meth:`Treadmill.plate_wrench` returns the **ground reaction**: the force and moment that the belt
  exerts on whatever stands on it, in the world frame, the moment taken about the plate origin ``O``
  (centre of the walking surface, z = 0). A body standing still reads Fz = +m g; a walker pushing off
  backwards reads Fx > 0. The reading is what an instrumented treadmill reports after zeroing:
  the treadmill's own weight is tared, and the belt box's linear momentum (a modelling artefact: a
  real belt loop has no net linear momentum) is removed. An optional pitch-moment artefact
  ``My += -pitch_inertia * dv/dt`` models the rollers' and belt loop's angular momentum (seed 002
  section 2.2); default 0.
* Centre of pressure on the walking surface (z = 0), from the wrench about ``O``:
  ``CoP_x = O_x - My / Fz``, ``CoP_y = O_y + Mx / Fz``; the free moment is
  ``Tz = Mz - (CoP_x - O_x) Fy + (CoP_y - O_y) Fx``.

Wrap
----
The belt slide has no end. After every physics step :meth:`Treadmill.post_step` checks the slide
position and, when it leaves [-w/2, +w/2], shifts it by exactly ``w`` (the wrap length) back into
that range. MuJoCo contacts have no position memory and the belt's flat top covers the walking area
before and after the shift, so contact forces are unchanged: the wrap is invisible to what stands on
the belt. The slide qpos therefore jumps at wraps; use :meth:`Treadmill.belt_travel` for the
unwrapped distance.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable, Mapping, Sequence

import mujoco
import numpy as np
from numba import njit

from .errors import BadInput

__all__ = [
    "Profile", "Constant", "Ramp", "Piecewise", "constant", "ramp", "piecewise", "as_profile",
    "add_treadmill", "belt_names", "Treadmill",
    "DEFAULTS", "SINGLE_BELT", "SPLIT_BELTS",
]

SINGLE_BELT = ("belt",)
SPLIT_BELTS = ("belt_left", "belt_right")  # +y is left

# Defaults of add_treadmill; models/common/treadmill.xml is the single belt built with these.
# Every figure is an estimate (see models/common/README.md).
DEFAULTS = dict(
    length=1.6,            # walking area along x [m]
    width=0.6,             # belt width [m] (split: each belt; default 0.3 there)
    split_width=0.3,       # default belt width of a split treadmill [m]
    gap=0.02,              # gap between split belts [m]
    wrap_length=0.5,       # belt shift at a wrap; the belt box is length + wrap_length long [m]
    thickness=0.02,        # belt box thickness below the walking surface [m]
    belt_mass=5.0,         # belt body mass [kg]
    armature=60.0,         # reflected inertia of rollers, motor and belt loop on the slide [kg]
    kv=1.0e4,              # speed-controller gain of the velocity actuator [N s/m]
    friction=1.0,          # sliding friction of the belt surface (MuJoCo default)
    plate_mass=20.0,       # force plate mass [kg] (tared; only for the picture and the raw reading)
    plate_thickness=0.05,  # plate slab under the belt [m]
)


# ------------------------------------------------------------------------------------------------
# Speed profiles: callables t [s] -> belt speed [m/s], cheap to evaluate (Python floats only).
# ------------------------------------------------------------------------------------------------

Profile = Callable[[float], float]


class Constant:
    """v(t) = v."""

    __slots__ = ("v",)

    def __init__(self, v: float):
        self.v = _finite(v, "speed")

    def __call__(self, t: float) -> float:
        return self.v

    def sample(self, t) -> np.ndarray:
        return np.full(np.shape(t), self.v, dtype=float)

    def __repr__(self) -> str:
        return f"constant({self.v!r})"


class Ramp:
    """v0 until t0, linear to v1 at t1, v1 afterwards."""

    __slots__ = ("v0", "v1", "t0", "t1", "_slope")

    def __init__(self, v0: float, v1: float, t0: float, t1: float):
        self.v0, self.v1 = _finite(v0, "v0"), _finite(v1, "v1")
        self.t0, self.t1 = _finite(t0, "t0"), _finite(t1, "t1")
        if not self.t1 > self.t0:
            raise BadInput(f"ramp needs t1 > t0, got t0={t0}, t1={t1}")
        self._slope = (self.v1 - self.v0) / (self.t1 - self.t0)

    def __call__(self, t: float) -> float:
        if t <= self.t0:
            return self.v0
        if t >= self.t1:
            return self.v1
        return self.v0 + self._slope * (t - self.t0)

    def sample(self, t) -> np.ndarray:
        return np.interp(t, [self.t0, self.t1], [self.v0, self.v1])

    def __repr__(self) -> str:
        return f"ramp({self.v0!r}, {self.v1!r}, {self.t0!r}, {self.t1!r})"


class Piecewise:
    """Linear interpolation through (times[i], speeds[i]); held constant before the first and after
    the last knot (as ``numpy.interp``). Evaluated by bisection on Python floats."""

    __slots__ = ("times", "speeds", "_n")

    def __init__(self, times: Sequence[float], speeds: Sequence[float]):
        ts = [float(t) for t in times]
        vs = [float(v) for v in speeds]
        if len(ts) != len(vs) or len(ts) < 1:
            raise BadInput(f"piecewise needs as many times as speeds (>= 1), got {len(ts)} and {len(vs)}")
        if not all(math.isfinite(x) for x in ts + vs):
            raise BadInput("piecewise times and speeds must be finite")
        if any(b <= a for a, b in zip(ts, ts[1:])):
            raise BadInput(f"piecewise times must increase strictly, got {ts}")
        self.times, self.speeds, self._n = ts, vs, len(ts)

    def __call__(self, t: float) -> float:
        ts = self.times
        if t <= ts[0]:
            return self.speeds[0]
        if t >= ts[-1]:
            return self.speeds[-1]
        i = bisect.bisect_right(ts, t)  # ts[i-1] <= t < ts[i]
        t0, t1 = ts[i - 1], ts[i]
        v0, v1 = self.speeds[i - 1], self.speeds[i]
        return v0 + (v1 - v0) * (t - t0) / (t1 - t0)

    def sample(self, t) -> np.ndarray:
        return np.interp(t, self.times, self.speeds)

    def __repr__(self) -> str:
        return f"piecewise({self.times!r}, {self.speeds!r})"


def constant(v: float) -> Constant:
    """Belt speed v [m/s] at all times."""
    return Constant(v)


def ramp(v0: float, v1: float, t0: float, t1: float) -> Ramp:
    """Speed v0 until t0, then linear to v1 at t1, then v1 [m/s, s]."""
    return Ramp(v0, v1, t0, t1)


def piecewise(times: Sequence[float], speeds: Sequence[float]) -> Piecewise:
    """Linear interpolation through the knots (times [s], speeds [m/s]), constant outside them."""
    return Piecewise(times, speeds)


def as_profile(speed: float | Profile) -> Profile:
    """A number becomes :func:`constant`; a callable ``v(t)`` is used as is."""
    if callable(speed):
        return speed
    return Constant(speed)


def _finite(x, what: str) -> float:
    try:
        x = float(x)
    except (TypeError, ValueError):
        raise BadInput(f"{what} must be a number, got {x!r}") from None
    if not math.isfinite(x):
        raise BadInput(f"{what} must be finite, got {x}")
    return x


# ------------------------------------------------------------------------------------------------
# The model
# ------------------------------------------------------------------------------------------------

def belt_names(split: bool) -> tuple[str, ...]:
    return SPLIT_BELTS if split else SINGLE_BELT


def add_treadmill(spec: mujoco.MjSpec, *, split: bool = False, x: float = 0.0, y: float = 0.0,
                  length: float = DEFAULTS["length"], width: float | None = None,
                  gap: float = DEFAULTS["gap"], wrap_length: float = DEFAULTS["wrap_length"],
                  thickness: float = DEFAULTS["thickness"], belt_mass: float = DEFAULTS["belt_mass"],
                  armature: float = DEFAULTS["armature"], kv: float = DEFAULTS["kv"],
                  max_force: float | None = None, friction: float = DEFAULTS["friction"],
                  plate_mass: float = DEFAULTS["plate_mass"],
                  plate_thickness: float = DEFAULTS["plate_thickness"]) -> tuple[str, ...]:
    """Build an instrumented treadmill into ``spec`` (its world body) and return the belt names.

    The walking surface is the plane z = 0, centred at (x, y). ``length`` is the walking area along
    x that the belt top always covers; ``width`` is the width of each belt (default 0.6 m single,
    0.3 m split); split belts are ``gap`` apart, ``belt_left`` at +y. ``max_force`` limits the motor
    force [N] (None: unlimited). See the module docstring for names and conventions.
    """
    for name, value in dict(length=length, gap=gap if split else 1.0, wrap_length=wrap_length,
                            thickness=thickness, belt_mass=belt_mass, kv=kv,
                            plate_thickness=plate_thickness, friction=friction).items():
        if not (math.isfinite(value) and value > 0):
            raise BadInput(f"treadmill {name} must be > 0, got {value}")
    if armature < 0 or plate_mass < 0:
        raise BadInput("treadmill armature and plate_mass must be >= 0")
    if max_force is not None and not (math.isfinite(max_force) and max_force > 0):
        raise BadInput(f"treadmill max_force must be > 0 or None, got {max_force}")
    if width is None:
        width = DEFAULTS["split_width"] if split else DEFAULTS["width"]
    if not width > 0:
        raise BadInput(f"treadmill width must be > 0, got {width}")
    names = belt_names(split)
    existing = {b.name for b in spec.bodies}
    clash = [n for n in names if n in existing or f"{n}_plate" in existing]
    if clash:
        raise BadInput(f"the scene already has treadmill bodies {clash}")
    if split:
        offsets = {"belt_left": y + 0.5 * (gap + width), "belt_right": y - 0.5 * (gap + width)}
    else:
        offsets = {"belt": y}
    half_box = 0.5 * (length + wrap_length)
    for name in names:
        plate = spec.worldbody.add_body(name=f"{name}_plate", pos=[x, offsets[name], 0.0])
        plate.add_geom(name=f"{name}_plate", type=mujoco.mjtGeom.mjGEOM_BOX,
                       size=[half_box, 0.5 * width, 0.5 * plate_thickness],
                       pos=[0.0, 0.0, -thickness - 0.5 * plate_thickness],
                       contype=0, conaffinity=0, mass=plate_mass, rgba=[0.55, 0.57, 0.6, 1.0])
        plate.add_site(name=f"{name}_plate", pos=[0.0, 0.0, 0.0], size=[0.01, 0.01, 0.01])
        belt = plate.add_body(name=name)
        belt.add_joint(name=name, type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1.0, 0.0, 0.0],
                       armature=armature, limited=mujoco.mjtLimited.mjLIMITED_FALSE)
        belt.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX,
                      size=[half_box, 0.5 * width, 0.5 * thickness], pos=[0.0, 0.0, -0.5 * thickness],
                      mass=belt_mass, friction=[friction, 0.005, 0.0001], rgba=[0.15, 0.15, 0.17, 1.0])
        act = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_velocity(kv=kv)
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        if max_force is not None:
            act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
            act.forcerange = [-float(max_force), float(max_force)]
        else:
            act.forcelimited = mujoco.mjtLimited.mjLIMITED_FALSE
        spec.add_sensor(name=f"{name}_force", type=mujoco.mjtSensor.mjSENS_FORCE,
                        objtype=mujoco.mjtObj.mjOBJ_SITE, objname=f"{name}_plate")
        spec.add_sensor(name=f"{name}_torque", type=mujoco.mjtSensor.mjSENS_TORQUE,
                        objtype=mujoco.mjtObj.mjOBJ_SITE, objname=f"{name}_plate")
        spec.add_numeric(name=f"{name}_wrap", data=[wrap_length], size=1)
        spec.add_exclude(bodyname1="world", bodyname2=name)
    return names


# ------------------------------------------------------------------------------------------------
# The device
# ------------------------------------------------------------------------------------------------

class _Belt:
    __slots__ = ("name", "joint", "qadr", "dadr", "act", "body", "plate", "site", "geom",
                 "force_adr", "torque_adr", "wrap", "lo", "hi", "index", "profile",
                 "pitch_inertia")


class Treadmill:
    """The belt device: drives every belt to its speed profile and wraps the belt slides.

    ``speed``: a number [m/s], a profile ``v(t)``, or a mapping belt name -> number or profile (for
    a split belt; belts not named keep still). ``belts``: which belts to drive (default: every belt
    found in the model, i.e. every slide joint ``B`` with a numeric ``B_wrap``). ``start_at_speed``:
    :meth:`reset` sets the belt velocity to ``v(t)`` so a run starts without spin-up.
    ``pitch_inertia`` [kg·m]: seed-002 roller/belt-loop pitch artefact added to plate readings.

    Bound to the model and data given to :meth:`reset`.
    """

    def __init__(self, speed: float | Profile | Mapping[str, float | Profile] = 0.0, *,
                 belts: Sequence[str] | None = None, wrap: bool = True, start_at_speed: bool = True,
                 pitch_inertia: float = 0.0):
        self._speed = speed
        self._want = tuple(belts) if belts is not None else None
        self.wrap_enabled = bool(wrap)
        self.start_at_speed = bool(start_at_speed)
        self.pitch_inertia = float(pitch_inertia)
        self.belts: dict[str, _Belt] = {}
        self._drive: list[tuple[int, Profile]] = []
        self._wraps: list[_Belt] = []
        self.model: mujoco.MjModel | None = None

    # -- discovery -------------------------------------------------------------------------------
    @staticmethod
    def find_belts(model: mujoco.MjModel) -> tuple[str, ...]:
        """Names of the treadmill belts in a compiled model (slide joint ``B`` + numeric ``B_wrap``)."""
        found = []
        for i in range(model.nnumeric):
            name = model.numeric(i).name
            if not name.endswith("_wrap"):
                continue
            belt = name[: -len("_wrap")]
            j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, belt)
            if j >= 0 and model.jnt_type[j] == mujoco.mjtJoint.mjJNT_SLIDE:
                found.append(belt)
        return tuple(found)

    @classmethod
    def owned_actuators(cls, model: mujoco.MjModel) -> tuple[int, ...]:
        """Ids of the belt motors in a compiled model. The device writes their ctrl at every step;
        a rig should not offer them to its controller (nor a runner overwrite them)."""
        return tuple(_actuator_of(model, mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, b), b)
                     for b in cls.find_belts(model))

    # -- protocol --------------------------------------------------------------------------------
    def reset(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        available = self.find_belts(model)
        if not available:
            raise BadInput("the model has no treadmill (no slide joint B with a numeric B_wrap); "
                           "include models/common/treadmill.xml or call treadmill.add_treadmill")
        speed = self._speed
        names = self._want if self._want is not None else available
        unknown = [n for n in names if n not in available]
        if isinstance(speed, Mapping):
            unknown += [n for n in speed if n not in available]
        if unknown:
            raise BadInput(f"unknown treadmill belt(s) {sorted(set(unknown))}; belts: {list(available)}")
        obj = mujoco.mjtObj
        self.model = model
        self.belts = {}
        for name in names:
            b = _Belt()
            b.name = name
            b.joint = mujoco.mj_name2id(model, obj.mjOBJ_JOINT, name)
            b.qadr = int(model.jnt_qposadr[b.joint])
            b.dadr = int(model.jnt_dofadr[b.joint])
            b.body = int(model.jnt_bodyid[b.joint])
            b.plate = int(model.body_parentid[b.body])
            if model.body(b.plate).name != f"{name}_plate":
                raise BadInput(f"treadmill belt {name!r} must be a child of body '{name}_plate'")
            b.geom = mujoco.mj_name2id(model, obj.mjOBJ_GEOM, name)
            b.act = _actuator_of(model, b.joint, name)
            b.site = mujoco.mj_name2id(model, obj.mjOBJ_SITE, f"{name}_plate")
            fs = mujoco.mj_name2id(model, obj.mjOBJ_SENSOR, f"{name}_force")
            ts = mujoco.mj_name2id(model, obj.mjOBJ_SENSOR, f"{name}_torque")
            if min(b.site, fs, ts) < 0:
                raise BadInput(f"treadmill belt {name!r} lacks its plate site or force/torque sensors")
            b.force_adr = int(model.sensor_adr[fs])
            b.torque_adr = int(model.sensor_adr[ts])
            b.wrap = float(model.numeric(f"{name}_wrap").data[0])
            b.lo, b.hi = -0.5 * b.wrap, 0.5 * b.wrap
            b.index = len(self.belts)
            if isinstance(speed, Mapping):
                b.profile = as_profile(speed.get(name, 0.0))
            else:
                b.profile = as_profile(speed)
            b.pitch_inertia = self.pitch_inertia
            self.belts[name] = b
        # constant speeds are written once, below: ctrl keeps its value between steps
        self._drive = [(b.act, b.profile) for b in self.belts.values() if not isinstance(b.profile, Constant)]
        self._wraps = [b for b in self.belts.values()] if self.wrap_enabled else []
        # the wrap state as arrays (one kernel call a step; the compiled loop shares them)
        self._wrap_qadr = np.array([b.qadr for b in self._wraps], dtype=np.int64)
        self._wrap_lo = np.array([b.lo for b in self._wraps])
        self._wrap_hi = np.array([b.hi for b in self._wraps])
        self._wrap_length = np.array([b.wrap for b in self._wraps])
        self._offset = np.zeros(len(self.belts))  # unwrapped travel offset per belt [m]
        self._count = np.zeros(len(self.belts), dtype=np.int64)  # wraps per belt
        self._qpos = data.qpos  # a view, valid while data lives
        t = float(data.time)
        for b in self.belts.values():
            q = float(data.qpos[b.qadr])
            if self.wrap_enabled and not (b.lo <= q <= b.hi):
                n = math.floor((q - b.lo) / b.wrap)
                data.qpos[b.qadr] = q - n * b.wrap
                self._offset[b.index] = n * b.wrap
            v = float(b.profile(t))
            data.ctrl[b.act] = -v
            if self.start_at_speed:
                data.qvel[b.dadr] = -v

    def control(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        t = data.time
        ctrl = data.ctrl
        for act, profile in self._drive:
            ctrl[act] = -profile(t)

    def post_step(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Wrap each belt slide back into its range, counting the unwrapped travel in the offsets."""
        if self._wrap_qadr.size:
            _wrap_belts(self._qpos, self._wrap_qadr, self._wrap_lo, self._wrap_hi, self._wrap_length,
                        self._offset, self._count)

    def compiled_control(self, model: mujoco.MjModel, data: mujoco.MjData):
        """:meth:`control` as a compiled-loop part (leg_testbench.compiled): nothing with constant
        speeds (ctrl keeps what reset wrote); None with a speed profile (profiles are Python)."""
        return () if not self._drive else None

    def compiled_post_step(self, model: mujoco.MjModel, data: mujoco.MjData):
        """:meth:`post_step` as a compiled-loop part."""
        if not self._wrap_qadr.size:
            return ()
        from .compiled import Call

        return (Call(_wrap_belts, (self._qpos, self._wrap_qadr, self._wrap_lo, self._wrap_hi, self._wrap_length,
                                   self._offset, self._count)),)

    # -- readings --------------------------------------------------------------------------------
    def _belt(self, belt: str | int) -> _Belt:
        if isinstance(belt, int):
            belt = tuple(self.belts)[belt]
        try:
            return self.belts[belt]
        except KeyError:
            raise KeyError(f"no belt {belt!r}; belts: {list(self.belts)}") from None

    def speed_command(self, t: float, belt: str | int = 0) -> float:
        """Profile speed of a belt at time t [m/s]."""
        return float(self._belt(belt).profile(t))

    def belt_speed(self, data: mujoco.MjData, belt: str | int = 0) -> float:
        """Actual belt surface speed [m/s], positive towards -x."""
        return -float(data.qvel[self._belt(belt).dadr])

    def belt_travel(self, data: mujoco.MjData, belt: str | int = 0) -> float:
        """Distance the belt surface has moved towards -x since reset, unwrapped [m]."""
        b = self._belt(belt)
        return -(float(data.qpos[b.qadr]) + float(self._offset[b.index]))

    @property
    def offsets(self) -> np.ndarray:
        """Per belt (in ``belts`` order), the travel the wraps took out of its slide [m]: the belt's
        unwrapped travel is -(slide position + offset)."""
        return self._offset

    def wraps(self, belt: str | int = 0) -> int:
        """How many times the belt was wrapped (either way) since reset."""
        return int(self._count[self._belt(belt).index])

    def plate_origin(self, data: mujoco.MjData, belt: str | int = 0) -> np.ndarray:
        """World position of the plate origin O (centre of the walking surface)."""
        return data.site_xpos[self._belt(belt).site].copy()

    def ground_geoms(self) -> list[int]:
        """Geom ids of the belt surfaces, e.g. as ``ground_geoms`` of a ContactSensor."""
        return [b.geom for b in self.belts.values()]

    def plate_wrench_raw(self, data: mujoco.MjData, belt: str | int = 0) -> tuple[np.ndarray, np.ndarray]:
        """The force/torque sensor pair as it is: the wrench the world exerts on the plate assembly
        (plate + belt + what the belt carries), world frame, moment about O. Untared."""
        f, t = self._raw(data, self._belt(belt))
        return np.array(f), np.array(t)

    def plate_wrench(self, data: mujoco.MjData, belt: str | int = 0) -> tuple[np.ndarray, np.ndarray]:
        """Ground reaction on what stands on the belt, from the plate sensors (module docstring):
        world-frame force [N] and moment about O [N·m]; Fz = +m g for a body standing still.

        Valid after mj_step/mj_forward with the sensors computed (sensordata, subtree_com and qacc
        belong to the same state; the wrap in post_step does not break that)."""
        f, t = self._zeroed(data, self._belt(belt))
        return np.array(f), np.array(t)

    def plate_cop(self, data: mujoco.MjData, belt: str | int = 0, fz_min: float = 1.0) -> np.ndarray:
        """Centre of pressure on the walking surface (world x, y, z=O_z) from the plate reading:
        ``CoP_x = O_x - My/Fz``, ``CoP_y = O_y + Mx/Fz``. NaN when Fz < fz_min [N]."""
        b = self._belt(belt)
        (fx, fy, fz), (mx, my, mz) = self._zeroed(data, b)
        if not fz >= fz_min:
            return np.full(3, np.nan)
        ox, oy, oz = data.site_xpos[b.site].tolist()
        return np.array([ox - my / fz, oy + mx / fz, oz])

    # Python-float arithmetic: numpy's cross/matmul on 3-vectors cost more than the physics step
    @staticmethod
    def _raw(data: mujoco.MjData, b: _Belt) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        r = data.site_xmat[b.site].tolist()
        s = data.sensordata
        f0, f1, f2 = s[b.force_adr:b.force_adr + 3].tolist()
        t0, t1, t2 = s[b.torque_adr:b.torque_adr + 3].tolist()
        return ((r[0] * f0 + r[1] * f1 + r[2] * f2, r[3] * f0 + r[4] * f1 + r[5] * f2,
                 r[6] * f0 + r[7] * f1 + r[8] * f2),
                (r[0] * t0 + r[1] * t1 + r[2] * t2, r[3] * t0 + r[4] * t1 + r[5] * t2,
                 r[6] * t0 + r[7] * t1 + r[8] * t2))

    def _zeroed(self, data: mujoco.MjData, b: _Belt):
        model = self.model
        (fx, fy, fz), (mx, my, mz) = self._raw(data, b)
        ox, oy, oz = data.site_xpos[b.site].tolist()
        # tare the treadmill's own weight w = -M g, which the world holds at the subtree COM c
        mass = float(model.body_subtreemass[b.plate])
        gx, gy, gz = model.opt.gravity.tolist()
        wx, wy, wz = -mass * gx, -mass * gy, -mass * gz
        cx, cy, cz = data.subtree_com[b.plate].tolist()
        cx, cy, cz = cx - ox, cy - oy, cz - oz
        fx, fy, fz = fx - wx, fy - wy, fz - wz
        mx -= cy * wz - cz * wy
        my -= cz * wx - cx * wz
        mz -= cx * wy - cy * wx
        # remove the belt box's own linear momentum rate m a along the slide axis
        a = float(data.qacc[b.dadr])
        if a != 0.0:
            ma = float(model.body_mass[b.body]) * a
            ax, ay, az = data.xaxis[b.joint].tolist()
            ax, ay, az = ma * ax, ma * ay, ma * az
            px, py, pz = data.xipos[b.body].tolist()
            px, py, pz = px - ox, py - oy, pz - oz
            fx, fy, fz = fx - ax, fy - ay, fz - az
            mx -= py * az - pz * ay
            my -= pz * ax - px * az
            mz -= px * ay - py * ax
            # belt speed v = -qvel, dv/dt = -qacc; the rollers' dL_y/dt = -J dv/dt
            my += b.pitch_inertia * a
        return (fx, fy, fz), (mx, my, mz)


PROFILE_CONSTANT, PROFILE_SAMPLED = 0, 1


def profile_table(profile) -> tuple[int, np.ndarray, float] | None:
    """A speed profile as :func:`profile_value`'s arguments (kind, values, rate): a Constant, or a profile
    of evenly spaced samples (``samples`` at ``rate`` Hz, linear between, held outside: RandomSpeed);
    None for the others (Ramp, Piecewise, a function), which stay Python."""
    if isinstance(profile, Constant):
        return PROFILE_CONSTANT, np.array([profile.v]), 0.0
    from .perturbation import RandomSpeed

    if isinstance(profile, RandomSpeed):
        return PROFILE_SAMPLED, np.ascontiguousarray(profile.samples, dtype=float), float(profile.rate)
    return None


@njit(cache=True)
def profile_value(t, kind, values, rate):
    """v(t) of a profile_table(): the same operations as the profile's own __call__."""
    if kind == PROFILE_CONSTANT:
        return values[0]
    x = t * rate
    n = values.shape[0]
    if x <= 0.0:
        return values[0]
    i = int(x)
    if i >= n - 1:
        return values[n - 1]
    f = x - i
    return values[i] + f * (values[i + 1] - values[i])


@njit(cache=True)
def _wrap_belts(qpos, qadr, lo, hi, length, offset, count):
    """Treadmill.post_step: a belt slide past either end of its range moves back by one wrap length."""
    for k in range(qadr.shape[0]):
        q = qpos[qadr[k]]
        if q < lo[k]:
            qpos[qadr[k]] = q + length[k]
            offset[k] -= length[k]
            count[k] += 1
        elif q > hi[k]:
            qpos[qadr[k]] = q - length[k]
            offset[k] += length[k]
            count[k] += 1


def _actuator_of(model: mujoco.MjModel, joint: int, name: str) -> int:
    a = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
    if a >= 0:
        return a
    for a in range(model.nu):
        if model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT and model.actuator_trnid[a, 0] == joint:
            return a
    raise BadInput(f"treadmill belt {name!r} has no actuator")
