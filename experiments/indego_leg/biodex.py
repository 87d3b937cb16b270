"""``indego-biodex``: the ankle virtual muscles (SOL, TA, GAS; no reflexes) programmed into the Indego's
knee motor, tested on a dynamometer (seed 002 §5.1, §5.3, Figs. 5.1–5.2). Rig ``indego_leg``,
``station=biodex``.

The knee behaves as an ankle (§5.1): the virtual ankle angle is the exo knee encoder's flexion minus
:data:`KNEE_NEUTRAL` (45°), dorsiflexion ↔ flexion; the VMR muscles (SOL, TA, GAS referenced as in
Geyer–Herr, ``controllers.vmr.gh_referenced_muscles``) get q = (hip 0°, knee 45°, that ankle angle), as the seed's
simulations, and their ankle torque is the knee motor's command (×``torque_scale``), clipped by the
drive at 40 N·m. Excitations come from the protocol: u_SOL = u_GAS = PF activation, u_TA = DF.

Protocol (``--set tests=`` a comma list, default all, run in this order; the dynamometer moves
between hold angles at 60 °/s with the muscles off):

* ``activation``: at ankle angles ``angles_deg`` (default 10, 0, −10, −20, −30: 10° DF to 30° PF), PF
  activated 0 → 1 (step) for 1 s, rest, then DF for 1 s (Fig. 5.1);
* ``max_df``: 5 maximal DF contractions (1 s on, 1 s off) held at 0°; ``max_pf``: 5 maximal PF at 25° PF;
* ``sine``: 5 s of 1 Hz sinusoidal activation 0–1, PF and DF out of phase, at 0°;
* ``sawtooth``: the ankle moved 10° DF ↔ 30° PF at 1 Hz (MATLAB ``sawtooth(2πt, 0.5)``, the symmetric
  sawtooth: a servo cannot make an instantaneous 40° return; the seed does not give the width), PF
  active for 5 s, then DF active for 5 s (Fig. 5.2);
* ``isokinetic``: PF at 30, 90 and ``slow_speed`` (10 °/s) from 10° DF to 30° PF with the PFs active,
  DF the other way with the DF active.

Measured torque: the dynamometer's reading (torque of the leg on the arm, knee-flexion = ankle-DF
sense) minus the reading of the same protocol with the motor off (the baseline run): the Biodex
gravity correction, which also removes the relaxed leg's passive torques.

Metrics: ``rms_command_vs_measured_nm`` (VMR command vs measured), ``rms_delivered_vs_measured_nm``
(the command after the 40 N·m limit), ``exo_knee_saturated_pct`` (of the run's physics steps),
``protocol_saturated_pct`` (the same of the protocol's own time, for a run of a test subset that the
default ``--duration`` outlasts), ``peak_command_over_limit`` (largest |command| / 40 N m),
``saturated_plantarflexion_pct`` (share of the over-limit samples that ask for plantarflexion); per
test ``<test>_peak_command_nm`` and ``<test>_peak_measured_nm`` (the signed value of largest
magnitude), ``<test>_saturated_s`` (its time with the command beyond 40 N m); and the Fig. 5.1 figures
``{pf,df}_torque_{0deg,30deg_pf}_nm`` (command, end of the 1 s activation) and their ``_measured``.
The seed gives Figs. 5.1–5.2 as plots only (no numbers); its statement is that at 0° the PFs give
more torque than the DFs, and at maximal PF the DFs more than the PFs.

Saturation (issue 17, model card): the seed maps the virtual ankle onto the knee one to one (§5.1: "the
electric motors are subject to the muscles prescribed to it"; no moment-arm or F_max scaling, no motor
figure) and asks for maximal and 0 → 1 activations, so the human-sized plantarflexors (SOL 4000 N, GAS
1500 N at 5 cm) command up to 124 N m at 0° and 183 N m at 10° DF, 3–4.6 × the Indego's 40 N m. The
§5.1 hardware tests alone (``--set tests=max_df,max_pf,sine,isokinetic``, :data:`HARDWARE_TESTS`)
saturate 17.4 % of their time, the whole protocol 18.5 %; ``torque_scale`` is the departure that
would fit the muscles to the motor (not the default).
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit
from scipy import signal

from leg_testbench.control import SignalInfo, Slot
from leg_testbench.controllers.indego_virtual_ankle import ACTUATORS, KNEE_NEUTRAL, SENSORS, IndegoVirtualAnkle
from leg_testbench.errors import BadInput
from leg_testbench.experiment import DurationNeed, Experiment, RunContext, Setup
from leg_testbench.rig import Param, Rig
from leg_testbench.sim import RunResult

from .rig import EXO_TORQUE_LIMIT, Dynamometer

MOVE_SPEED = math.radians(60.0)  # rad/s between hold angles
TESTS = ("activation", "max_df", "max_pf", "sine", "sawtooth", "isokinetic")
DF_LIMIT, PF_LIMIT = math.radians(10.0), math.radians(-30.0)  # 10° DF, 30° PF (seed §5.1)
DRIVE_LIMIT_NM = EXO_TORQUE_LIMIT  # the Indego knee drive, 40 N m (devices.md §2, Farris et al. 2011)
# §5.1's hardware protocol proper (the Biodex tests); "activation" and "sawtooth" are §5.1's/§5.3's
# simulation checks of the muscles (Figs. 5.1–5.2), run here on the rig as well
HARDWARE_TESTS = ("max_df", "max_pf", "sine", "isokinetic")


@dataclass(frozen=True)
class Segment:
    """One piece of the protocol: local time s in [0, duration) -> (ankle angle [rad, DF > 0], u_PF, u_DF)."""

    test: str
    duration: float
    angle: Callable[[float], float]
    u_pf: Callable[[float], float]
    u_df: Callable[[float], float]


# The protocol's waveforms as small callables that also say what they are (kind, parameters), so the
# compiled loop evaluates them with the same operations (_wave): s is a segment's local time.
CONST, WINDOW, PULSES, RAMP, COSINE, SAWTOOTH = range(6)


@dataclass(frozen=True)
class _Wave:
    kind: int
    p: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)

    def __call__(self, s: float) -> float:
        a, b, c, d = self.p
        if self.kind == CONST:
            return a
        if self.kind == WINDOW:  # 1 on [a, b)
            return 1.0 if a <= s < b else 0.0
        if self.kind == PULSES:  # a pulses of b on, c off
            return 1.0 if (s % (b + c)) < b and s < a * (b + c) else 0.0
        if self.kind == RAMP:  # from a to b at speed c from d on
            t_move = abs(b - a) / c
            return a if s < d else (b if s >= d + t_move else a + (b - a) * (s - d) / t_move)
        if self.kind == COSINE:  # 0.5 (1 + a cos 2πs)
            return 0.5 * (1 + a * math.cos(2 * math.pi * s)) if a > 0 else 0.5 * (1 - math.cos(2 * math.pi * s))
        # SAWTOOTH: a + b sawtooth(2π max(s - c, 0), 0.5) (scipy.signal's triangle)
        return a + b * float(signal.sawtooth(2 * math.pi * max(s - c, 0.0), 0.5))

    def row(self) -> list[float]:
        return [float(self.kind), *self.p]


def _const(v: float) -> _Wave:
    return _Wave(CONST, (v, 0.0, 0.0, 0.0))


def _window(on: float, off: float) -> _Wave:
    return _Wave(WINDOW, (on, off, 0.0, 0.0))


def _pulses(n: int, on: float = 1.0, off: float = 1.0) -> _Wave:
    return _Wave(PULSES, (float(n), on, off, 0.0))


def _ramp(a0: float, a1: float, speed: float, start: float) -> _Wave:
    return _Wave(RAMP, (a0, a1, speed, start))


@njit(cache=True)
def _wave(row, s):
    """_Wave.__call__ for a table row (kind, a, b, c, d): the same operations."""
    kind, a, b, c, d = row[0], row[1], row[2], row[3], row[4]
    if kind == CONST:
        return a
    if kind == WINDOW:
        return 1.0 if a <= s < b else 0.0
    if kind == PULSES:
        return 1.0 if (s % (b + c)) < b and s < a * (b + c) else 0.0
    if kind == RAMP:
        t_move = abs(b - a) / c
        return a if s < d else (b if s >= d + t_move else a + (b - a) * (s - d) / t_move)
    if kind == COSINE:
        return 0.5 * (1 + a * math.cos(2 * math.pi * s)) if a > 0 else 0.5 * (1 - math.cos(2 * math.pi * s))
    t = 2 * math.pi * max(s - c, 0.0)  # scipy.signal.sawtooth(t, 0.5) for t >= 0: its mod, its two branches
    tmod = np.fmod(t, 2 * math.pi)
    if tmod == 0.0:
        tmod = 0.0
    w = 0.5
    y = tmod / (math.pi * w) - 1 if tmod < w * 2 * math.pi else (math.pi * (w + 1) - tmod) / (math.pi * (1 - w))
    return a + b * y


def protocol(tests: tuple[str, ...], angles_deg: tuple[float, ...], slow_speed: float) -> list[Segment]:
    segs: list[Segment] = []
    zero = _const(0.0)
    for test in tests:
        if test == "activation":
            for a in angles_deg:
                segs.append(Segment(f"activation_{a:g}", 3.3, _const(math.radians(a)), _window(0.3, 1.3),
                                    _window(1.8, 2.8)))
        elif test == "max_df":
            segs.append(Segment("max_df", 10.0, _const(0.0), zero, _pulses(5)))
        elif test == "max_pf":
            segs.append(Segment("max_pf", 10.0, _const(math.radians(-25.0)), _pulses(5), zero))
        elif test == "sine":
            segs.append(Segment("sine", 5.0, _const(0.0), _Wave(COSINE, (-1.0, 0.0, 0.0, 0.0)),
                                _Wave(COSINE, (1.0, 0.0, 0.0, 0.0))))
        elif test == "sawtooth":
            mid, amp = 0.5 * (DF_LIMIT + PF_LIMIT), 0.5 * (DF_LIMIT - PF_LIMIT)
            # sawtooth(2π s, 0.5) starts at -1: the ankle starts at 30° PF; 0.3 s hold first
            saw = _Wave(SAWTOOTH, (mid, amp, 0.3, 0.0))
            segs.append(Segment("sawtooth_pf", 5.3, saw, _window(0.0, 5.3), zero))
            segs.append(Segment("sawtooth_df", 5.3, saw, zero, _window(0.0, 5.3)))
        elif test == "isokinetic":
            for label, speed in (("30", math.radians(30.0)), ("90", math.radians(90.0)), ("slow", slow_speed)):
                t_move = (DF_LIMIT - PF_LIMIT) / speed
                d = 0.5 + t_move + 0.3
                segs.append(Segment(f"pf_{label}", d, _ramp(DF_LIMIT, PF_LIMIT, speed, 0.5), _window(0.2, 0.5 + t_move),
                                    zero))
                segs.append(Segment(f"df_{label}", d, _ramp(PF_LIMIT, DF_LIMIT, speed, 0.5), zero,
                                    _window(0.2, 0.5 + t_move)))
        else:
            raise BadInput(f"--set tests: unknown test {test!r}; tests: {', '.join(TESTS)}")
    return _with_moves(segs)


def _with_moves(segs: list[Segment]) -> list[Segment]:
    """Insert a dynamometer move (60 °/s, muscles off, 0.3 s rest after) where the angle jumps."""
    out: list[Segment] = []
    for seg in segs:
        if out:
            a0, a1 = out[-1].angle(out[-1].duration - 1e-9), seg.angle(0.0)
            if abs(a1 - a0) > 1e-6:
                out.append(Segment("move", abs(a1 - a0) / MOVE_SPEED + 0.3, _ramp(a0, a1, MOVE_SPEED, 0.0),
                                   _const(0.0), _const(0.0)))
        out.append(seg)
    return out


class Timeline:
    """The segments laid end to end; after the last one its final state is held."""

    def __init__(self, segments: list[Segment]):
        self.segments = segments
        self.starts = np.concatenate(([0.0], np.cumsum([s.duration for s in segments])))
        self.duration = float(self.starts[-1])
        self._starts = self.starts.tolist()

    def locate(self, t: float) -> tuple[int, float]:
        i = min(max(bisect.bisect_right(self._starts, t) - 1, 0), len(self.segments) - 1)
        return i, min(t - self._starts[i], self.segments[i].duration - 1e-9)

    def angle(self, t: float) -> float:
        i, s = self.locate(t)
        return self.segments[i].angle(s)

    def excitation(self, t: float) -> tuple[float, float]:
        i, s = self.locate(t)
        seg = self.segments[i]
        return seg.u_pf(s), seg.u_df(s)

    def knee_angle(self, t: float) -> float:
        """Dynamometer (= exo knee) flexion for the virtual ankle angle at t [rad]."""
        return KNEE_NEUTRAL + self.angle(t)

    def table(self) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """(starts, durations, waves (segment, angle/u_pf/u_df, kind + 4 parameters)) for the compiled
        loop (_locate, _wave), or None where a segment's waveform is not a _Wave."""
        waves = [(seg.angle, seg.u_pf, seg.u_df) for seg in self.segments]
        if not all(isinstance(w, _Wave) for ws in waves for w in ws):
            return None
        return (np.array(self._starts), np.array([seg.duration for seg in self.segments]),
                np.array([[w.row() for w in ws] for ws in waves]))


@njit(cache=True)
def _locate(starts, durations, t):
    """Timeline.locate: (segment, local time), the last segment held."""
    n = durations.shape[0]
    i = min(max(np.searchsorted(starts, t, side="right") - 1, 0), n - 1)
    return i, min(t - starts[i], durations[i] - 1e-9)


@njit(cache=True)
def _knee_on_timeline(t, starts, durations, waves, ctrl, act):
    """Dynamometer.control on a Timeline: the arm at KNEE_NEUTRAL + the protocol's angle."""
    i, s = _locate(starts, durations, t)
    ctrl[act] = KNEE_NEUTRAL + _wave(waves[i, 0], s)


@njit(cache=True)
def _excitation(t, starts, durations, waves, out):
    i, s = _locate(starts, durations, t)
    out[0], out[1] = _wave(waves[i, 1], s), _wave(waves[i, 2], s)


class Excitation:
    """Protocol input: the PF (SOL, GAS) and DF (TA) excitations the timeline asks for at t, as
    ``reference/u_pf`` and ``reference/u_df`` (0–1)."""

    infos = (SignalInfo("reference/u_pf", "", 0.0, 1.0, "plantarflexor (SOL, GAS) excitation of the protocol"),
             SignalInfo("reference/u_df", "", 0.0, 1.0, "dorsiflexor (TA) excitation of the protocol"))

    def __init__(self, tl: "Timeline"):
        self.tl = tl

    def read(self, t: float, data, out: np.ndarray) -> None:
        out[0], out[1] = self.tl.excitation(t)

    def compiled(self, model, data, out: np.ndarray):
        table = self.tl.table()
        if table is None:
            return None
        from leg_testbench.compiled import Call

        return (Call(_excitation, (*table, out)),)


def _tests(p: Mapping[str, Any]) -> tuple[str, ...]:
    return tuple(x.strip() for x in str(p["tests"]).split(",") if x.strip()) or TESTS


def _angles(p: Mapping[str, Any]) -> tuple[float, ...]:
    try:
        return tuple(float(x) for x in str(p["angles_deg"]).split(",") if x.strip())
    except ValueError:
        raise BadInput(f"--set angles_deg: a comma list of degrees, got {p['angles_deg']!r}") from None


def timeline(p: Mapping[str, Any]) -> Timeline:
    return Timeline(protocol(_tests(p), _angles(p), math.radians(p["slow_speed_deg_s"])))


DEFAULT_DURATION = Timeline(protocol(TESTS, (10.0, 0.0, -10.0, -20.0, -30.0), math.radians(10.0))).duration


# the dynamometer servo's start transient (the arm and the strapped shin pulled onto the protocol angle
# from rest, ~19 kN m for a few ms): left out of the metrics and the plots [s]
SETTLE_S = 0.2


def signed_peak(x: np.ndarray) -> float:
    return float(x[np.argmax(np.abs(x))]) if x.size else math.nan


class IndegoBiodex(Experiment):
    name = "indego-biodex"
    rig = "indego_leg"
    controller = "indego virtual ankle muscles (VMR, no reflexes) in the knee motor"
    description = "Seed 002 §5.1: ankle virtual muscles in the Indego knee on a Biodex, isometric and isokinetic tests"
    duration = DEFAULT_DURATION
    min_duration = DEFAULT_DURATION  # duration_needs(): the whole protocol (each test has its own metrics)
    rig_defaults = {"station": "biodex"}
    params = (
        Param("tests", ",".join(TESTS), "", f"comma list of tests to run, in order: {', '.join(TESTS)}"),
        Param("angles_deg", "10,0,-10,-20,-30", "deg", "ankle angles of the activation test (DF > 0)"),
        Param("slow_speed_deg_s", 10.0, "deg/s", "speed of the slow isokinetic trial (estimate)", 1.0, 60.0),
        Param("torque_scale", 1.0, "", "knee command = scale x VMR ankle torque (1: the muscles as they are)", 0.0, 10.0),
        Param("substeps", 5, "", "Rosenbrock steps per 1 ms control period", 1, 100),
        Param("motor_on", True, "", "the knee motor runs the muscles (off: the gravity-correction trial)"),
    )

    slots = (Slot("exo", "the Indego's knee (and hip) motor torque, from the knee encoder and the protocol's "
                  "PF/DF excitations", sensors=SENSORS, actuators=ACTUATORS),)
    inputs = Excitation.infos

    def duration_needs(self, p: Mapping[str, Any]) -> tuple[DurationNeed, ...]:
        end = timeline(p).duration
        return (DurationNeed(end - 1e-6, ("*",), f"the protocol's tests ({p['tests']}) end at {end:.4g} s"),)

    def setup(self, rig: Rig, p: Mapping[str, Any], seed: int) -> Setup:
        if rig.params["station"] != "biodex":
            raise BadInput("indego-biodex needs the rig's station=biodex")
        tl = timeline(p)

        def virtual_ankle(ctx) -> IndegoVirtualAnkle:
            q = ctx.params
            return IndegoVirtualAnkle(ctx.period, q["substeps"], q["torque_scale"], q["motor_on"])

        k0 = tl.knee_angle(0.0)
        return Setup(controllers={"exo": virtual_ankle}, inputs=[Excitation(tl)], devices=(Dynamometer(tl.knee_angle),),
                     initial_qpos={"knee": k0, "exo_knee": k0, "dyno": k0})

    def baseline(self, p: Mapping[str, Any]) -> Mapping[str, Any] | None:
        # the gravity-correction trial: the motors off, whatever controller fills the exo slot
        return {"motor_on": False, "exo_motors": "off"} if p["motor_on"] else None

    def metrics(self, run: RunContext) -> dict[str, Any]:
        result, rig, p, baseline = run.result, run.rig, run.params, run.baseline
        return biodex_metrics(result, baseline, timeline(p))

    def plots(self, run: RunContext, out_dir: Path) -> list[Path]:
        result, rig, p = run.result, run.rig, run.params
        return biodex_plots(result, timeline(p), out_dir)


def measured_torque(result: RunResult, baseline: RunResult | None) -> np.ndarray:
    """Dynamometer torque, gravity-corrected by the motor-off run when there is one [N m]."""
    tau = result.trace["sensors/dyno_torque"]
    if baseline is None:
        return tau.copy()
    n = min(tau.size, baseline.trace.t.size)
    out = np.full(tau.size, np.nan)
    out[:n] = tau[:n] - baseline.trace["sensors/dyno_torque"][:n]
    return out


def biodex_metrics(result: RunResult, baseline: RunResult | None, tl: Timeline) -> dict[str, Any]:
    tr = result.trace
    t = tr.t
    cmd = tr["commands/exo_knee"]
    delivered = np.clip(cmd, -DRIVE_LIMIT_NM, DRIVE_LIMIT_NM)
    meas = measured_torque(result, baseline)
    ok = np.isfinite(meas) & (t >= SETTLE_S)
    def rms(x):  # NaN for a run that ends within SETTLE_S, not numpy's mean of an empty array
        return float(np.sqrt(np.mean(x ** 2))) if x.size else math.nan

    over = np.abs(cmd) > DRIVE_LIMIT_NM  # the command beyond the knee drive (no power limit: 40 N m at any speed)
    m: dict[str, Any] = {
        "rms_command_vs_measured_nm": rms(cmd[ok] - meas[ok]),
        "rms_delivered_vs_measured_nm": rms(delivered[ok] - meas[ok]),
        "exo_knee_saturated_pct": 100.0 * float(result.drive_saturation.get("exo_knee", 0.0)),
        "gravity_corrected": baseline is not None,
        # where the saturation comes from (issue 17): the largest command over the drive's 40 N m, and
        # the share of the over-limit samples that ask for plantarflexion (SOL, GAS)
        "peak_command_over_limit": float(np.max(np.abs(cmd)) / DRIVE_LIMIT_NM) if cmd.size else math.nan,
        # the engine's figure is of the whole run; a run of a protocol subset holds its last state (muscles
        # off) until the default --duration: the share of the protocol's own time
        "protocol_saturated_pct": (100.0 * float(result.drive_saturation.get("exo_knee", 0.0)) * result.sim_time
                                   / min(result.sim_time, tl.duration)) if result.sim_time > 0 else math.nan,
        "protocol_duration_s": tl.duration,
        "saturated_plantarflexion_pct": 100.0 * float(np.mean(cmd[over] < 0.0)) if np.any(over) else 0.0,
    }
    for i, seg in enumerate(tl.segments):
        if seg.test == "move":
            continue
        # a test the run does not reach (a short --duration): its metrics are NaN (an empty window)
        w = (t >= tl.starts[i]) & (t < tl.starts[i + 1]) & ok
        m[f"{seg.test}_peak_command_nm"] = signed_peak(cmd[w])
        m[f"{seg.test}_peak_measured_nm"] = signed_peak(meas[w])
        # the test's own time with the command beyond the drive (of the trace samples) [s]
        m[f"{seg.test}_saturated_s"] = (float(np.count_nonzero(over[w]) / np.count_nonzero(w) * seg.duration)
                                        if np.any(w) else math.nan)
        if seg.test.startswith("activation_"):
            for group, at in (("pf", 1.29), ("df", 2.79)):
                if tl.starts[i] + at > result.sim_time:
                    m[f"{seg.test}_{group}_command_nm"] = m[f"{seg.test}_{group}_measured_nm"] = math.nan
                    continue
                k = min(np.searchsorted(t, tl.starts[i] + at), t.size - 1)
                m[f"{seg.test}_{group}_command_nm"] = float(cmd[k])
                m[f"{seg.test}_{group}_measured_nm"] = float(meas[k])
    for label, key in (("0deg", "activation_0"), ("30deg_pf", "activation_-30")):
        for group in ("pf", "df"):
            if f"{key}_{group}_command_nm" in m:
                m[f"{group}_torque_{label}_nm"] = m[f"{key}_{group}_command_nm"]
                m[f"{group}_torque_{label}_measured_nm"] = m[f"{key}_{group}_measured_nm"]
    return m


def biodex_plots(result: RunResult, tl: Timeline, out_dir: Path) -> list[Path]:
    from leg_testbench.plots import _figure

    tr = result.trace
    t = tr.t
    cmd = tr["commands/exo_knee"]
    paths = []
    for fig_no, prefix, title in ((1, "activation_", "Isometric (Fig. 5.1): PF then DF activated at each angle"),
                                  (2, "sawtooth_", "Isokinetic (Fig. 5.2): 10° DF – 30° PF at 1 Hz")):
        idx = [i for i, s in enumerate(tl.segments) if s.test.startswith(prefix) and tl.starts[i] < result.sim_time]
        if not idx:
            continue
        w = (t >= max(tl.starts[idx[0]], SETTLE_S)) & (t < tl.starts[idx[-1] + 1])
        plt, fig, ax = _figure(3, 1, (9.0, 8.0))
        ax[0, 0].plot(t[w], cmd[w], label="VMR command")
        ax[0, 0].plot(t[w], np.clip(cmd[w], -40, 40), "--", label="after the 40 N m limit")
        ax[0, 0].plot(t[w], tr["sensors/dyno_torque"][w], lw=0.8, label="dynamometer (raw)")
        # the axis from the commanded range (a transient in the raw reading does not flatten it)
        lo, hi = float(np.min(cmd[w])), float(np.max(cmd[w]))
        pad = 0.15 * max(hi - lo, 1.0)
        ax[0, 0].set_ylim(lo - pad, hi + pad)
        ax[0, 0].set_ylabel("ankle torque [N m]\n(+ dorsiflexion)")
        ax[0, 0].legend(fontsize=8)
        ax[1, 0].plot(t[w], tr["reference/u_pf"][w], label="PF (SOL, GAS)")
        ax[1, 0].plot(t[w], tr["reference/u_df"][w], label="DF (TA)")
        ax[1, 0].set_ylabel("excitation [0–1]")
        ax[1, 0].legend(fontsize=8)
        ax[2, 0].plot(t[w], np.degrees(tr["sensors/knee_angle"][w] - KNEE_NEUTRAL))  # the virtual ankle
        ax[2, 0].set_ylabel("ankle angle [deg]\n(+ DF)")
        ax[2, 0].set_xlabel("time [s]")
        fig.suptitle(title)
        path = out_dir / f"fig5_{fig_no}.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        paths.append(path)
    return paths


EXPERIMENT = IndegoBiodex()
