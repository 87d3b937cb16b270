"""The runner's loop as one compiled kernel (issue 16): physics, devices, sensors, inputs, controller,
drive limits and the trace row, with no Python between two checks.

MuJoCo's ``mj_step1``/``mj_step2`` are called from numba through the library the Python bindings load
(``libmujoco``), on the same ``mjModel``/``mjData`` as the bindings (their ``_address``): the same
functions on the same memory, so the same trajectory as the Python loop, bit for bit (tested).

Each part of a run offers its compiled form as :class:`Call` s: a numba kernel and its arguments
(views into MjData and the part's own arrays, bound once per run). The runner asks every part; when
all of them have one, it generates the loop for that combination of kernels (one small module per
combination, kept with numba's cache so a process compiles it once per machine) and runs it in
chunks that end where Python has work: a recorder's full buffer, the divergence and safety check, a
noise block to draw, a bad command. A user's own controller without a compiled form runs in the Python
loop, unchanged (DESIGN.md "The loop").

Call conventions (what the generated loop passes besides a Call's own ``args``):

* device control and post-step, controller: ``fn(*args)`` (``fn(t, *args)`` with ``with_time``);
* protocol input: ``fn(t, *args)`` with ``t`` the tick time;
* probe: ``fn(t, row, *args)`` with ``row`` the tick's trace row (the probe writes its columns).
"""

from __future__ import annotations

import ctypes
import glob
import hashlib
import importlib.util
import math
import os
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import llvmlite.binding as llvm
import mujoco
import numpy as np
from numba import carray, njit, types
from numba.core import cgutils
from numba.extending import intrinsic

_LIB = sorted(glob.glob(os.path.join(os.path.dirname(mujoco.__file__), "libmujoco.so*"))
              + glob.glob(os.path.join(os.path.dirname(mujoco.__file__), "libmujoco*.dylib")))
if _LIB:
    llvm.load_library_permanently(_LIB[0])
AVAILABLE = bool(_LIB)  # elsewhere (Windows wheels) the Python loop runs
mj_step1 = types.ExternalFunction("mj_step1", types.void(types.uintp, types.uintp))
mj_step2 = types.ExternalFunction("mj_step2", types.void(types.uintp, types.uintp))
# mj_objectVelocity(m, d, object type, id, result[6], local frame): the result as an array's address
mj_objectVelocity = types.ExternalFunction("mj_objectVelocity", types.void(types.uintp, types.uintp, types.intc,
                                                                           types.intc, types.uintp, types.intc))
# mj_contactForce(m, d, contact id, result[6]): the result as the address of a float64 array
mj_contactForce = types.ExternalFunction("mj_contactForce", types.void(types.uintp, types.uintp, types.intc,
                                                                       types.uintp))

# why a chunk ended
OK, NEED_NOISE, BAD_COMMAND, DIVERGED, UNSAFE = 0, 1, 2, 3, 4


@dataclass(frozen=True)
class Call:
    """One compiled piece of the loop: ``fn`` a module-level numba kernel, ``args`` what it is given."""

    fn: object
    args: tuple = ()
    with_time: bool = False  # a controller's or device's kernel that takes the time first: fn(t, *args)

    def __post_init__(self):
        py = getattr(self.fn, "py_func", None)
        if py is None or "<" in py.__qualname__:
            raise TypeError(f"{self.fn!r} is not a module-level numba kernel")


def _address(a: np.ndarray) -> int:
    return int(a.__array_interface__["data"][0])


def time_view(data: mujoco.MjData) -> np.ndarray:
    """A one-element float64 array over ``data.time`` (a double of mjData that the bindings give as a
    Python float). mjData declares ``mjtNum time; mjtNum energy[2];``, and ``energy`` is a numpy view:
    the double before it, checked with two marker values."""
    view = np.ctypeslib.as_array((ctypes.c_double * 1).from_address(_address(data.energy) - 8))
    saved = data.time
    try:
        for marker in (1234.56789e-3, -9876.54321e-7):
            data.time = marker
            if view[0] != marker:
                raise RuntimeError("mjData.time is not before mjData.energy in this MuJoCo")
    finally:
        data.time = saved
    return view


# -- mjData's arena arrays from numba --------------------------------------------------------------
# The contacts and constraint rows live in mjData's arena, at addresses that can change from step to
# step; mjData holds their sizes and pointers. Their places in the struct are found once on a scratch
# model (two islands, so no pointer aliases another) and checked against the bindings on the run's own
# data before any use (a mismatch: the Python loop runs).

@intrinsic
def _void_pointer(typingctx, address):
    if not isinstance(address, types.Integer):
        return None

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], cgutils.voidptr_t)

    return types.voidptr(address), codegen


@dataclass(frozen=True)
class ArenaViews:
    """Numpy views over mjData's fixed fields: ``sizes`` (int32: ncon, ne, nf, nl, nefc), ``pointers``
    (uint64: contact, efc_type, efc_id) and ``efc_force`` (uint64); mjContact's stride and the offset
    of its ``geom`` pair, in int32 words."""

    sizes: np.ndarray
    pointers: np.ndarray
    efc_force: np.ndarray
    contact_words: int
    geom_word: int


_ARENA: dict | None = None


def _arena_layout() -> dict | None:
    global _ARENA
    if _ARENA is None:
        xml = ("<mujoco><worldbody><geom type='plane' size='1 1 .1'/>"
               "<body pos='0 0 .1'><freejoint/><geom type='box' size='.1 .1 .1'/></body>"
               "<body pos='.5 0 .1'><freejoint/><geom type='box' size='.1 .1 .1'/></body></worldbody></mujoco>")
        model = mujoco.MjModel.from_xml_string(xml)
        data = mujoco.MjData(model)
        for _ in range(20):
            mujoco.mj_step(model, data)
        time_off = _address(data.energy) - 8 - data._address
        ints = np.ctypeslib.as_array((ctypes.c_int32 * (time_off // 4)).from_address(data._address))
        words = np.ctypeslib.as_array((ctypes.c_uint64 * 1500).from_address(data._address + time_off))

        def places(address):
            return [time_off + 8 * int(k) for k in np.flatnonzero(words == address)]

        ncon = [4 * int(k) for k in np.flatnonzero(ints == data.ncon)]
        nefc = {4 * int(k) for k in np.flatnonzero(ints == data.nefc)}
        sizes = [c for c in ncon if c + 16 in nefc]
        efc_type, efc_id, efc_force = places(_address(data.efc_type)), places(_address(data.efc_id)), places(
            _address(data.efc_force))
        contact = places(_address(data.contact.dist))
        layout = None
        if (data.ncon, data.nisland) == (8, 2) and len(sizes) == 1 and len(efc_type) == len(efc_id) == len(
                efc_force) == 1 and efc_id[0] == efc_type[0] + 8 and efc_type[0] - 8 in contact:
            c = data.contact
            layout = {"sizes": sizes[0], "pointers": efc_type[0] - 8, "efc_force": efc_force[0],
                      "contact_words": c.dist.strides[0] // 4, "geom_word": (_address(c.geom) - _address(c.dist)) // 4}
        _ARENA = {"layout": layout}
    return _ARENA["layout"]


def arena_views(data: mujoco.MjData) -> ArenaViews | None:
    """The views for this MjData, checked against the bindings now; None where the layout is unknown."""
    layout = _arena_layout()
    if layout is None:
        return None
    base = data._address
    views = ArenaViews(
        np.ctypeslib.as_array((ctypes.c_int32 * 5).from_address(base + layout["sizes"])),
        np.ctypeslib.as_array((ctypes.c_uint64 * 3).from_address(base + layout["pointers"])),
        np.ctypeslib.as_array((ctypes.c_uint64 * 1).from_address(base + layout["efc_force"])),
        layout["contact_words"], layout["geom_word"])
    ok = int(views.sizes[0]) == data.ncon and int(views.sizes[4]) == data.nefc
    if data.nefc:
        ok = ok and int(views.pointers[1]) == _address(data.efc_type) and int(views.pointers[2]) == _address(
            data.efc_id) and int(views.efc_force[0]) == _address(data.efc_force)
    if data.ncon:
        ok = ok and int(views.pointers[0]) == _address(data.contact.dist)
    return views if ok else None


@njit(cache=True)
def efc_rows(sizes, pointers, efc_force):
    """(nefc, efc_type, efc_id, efc_force) of the current step, as arrays over mjData's arena."""
    n = sizes[4]
    m = max(n, 1)
    kinds = carray(_void_pointer(pointers[1]), (m,), np.int32)
    ids = carray(_void_pointer(pointers[2]), (m,), np.int32)
    force = carray(_void_pointer(efc_force[0]), (m,), np.float64)
    return n, kinds, ids, force


@njit(cache=True)
def contact_words(sizes, pointers, contact_words):
    """(ncon, the contacts as int32 words): contact i's geom pair at i * contact_words + geom_word."""
    n = sizes[0]
    return n, carray(_void_pointer(pointers[0]), (max(n, 1) * contact_words,), np.int32)


@njit(cache=True)
def take(source, index, out):
    """out[k] = source[index[k]] (a slot's frame from the runner's)."""
    for k in range(index.shape[0]):
        out[k] = source[index[k]]


@njit(cache=True)
def scatter(source, index, out):
    """out[index[k]] = source[k] (a slot's commands or signals into the bank's)."""
    for k in range(index.shape[0]):
        out[index[k]] = source[k]


@njit(cache=True)
def limit_drives(hold, ctrl, qvel, slot, actuator, dof, peak_torque, peak_power, saturated):
    """DriveLimits.apply_limited: each speed-limited drive's command clipped to min(peak torque,
    peak power / |speed|), counting the saturated steps; the same arithmetic."""
    for k in range(slot.shape[0]):
        s = slot[k]
        speed = abs(qvel[dof[k]])
        limit = peak_torque[k] if speed * peak_torque[k] <= peak_power[k] else peak_power[k] / speed
        value = hold[s]
        if value > limit:
            value = limit
            saturated[s] += 1
        elif value < -limit:
            value = -limit
            saturated[s] += 1
        ctrl[actuator[k]] = value


def cache_dir() -> Path:
    """Where the generated loops live (numba caches their machine code beside them)."""
    root = os.environ.get("LEG_TESTBENCH_CACHE") or os.environ.get("NUMBA_CACHE_DIR")
    if root:
        return Path(root) / "leg_testbench_loops"
    home = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return home / "leg_testbench" / "loops"


_LOOPS: dict[str, object] = {}


def loop_for(groups: dict[str, list[Call]]) -> object:
    """The chunk kernel for these calls (generated once per combination of kernels and per process)."""
    source = _source(groups)
    key = hashlib.sha256(source.encode()).hexdigest()[:16]
    if key not in _LOOPS:
        _LOOPS[key] = _load(source, key)
    return _LOOPS[key]


_GROUP_ORDER = ("control", "sensors", "inputs", "controller", "probes", "post", "before_tick", "late", "record",
                "safety")


class _Kernels:
    """A generated module's kernels: one import and alias each, and the digest of their files (numba's
    cache does not see a change in a called kernel: an edited kernel gives another module)."""

    def __init__(self):
        self._alias: dict[tuple[str, str], str] = {}
        self.imports: list[str] = []

    def alias(self, call: Call) -> str:
        py = call.fn.py_func
        ref = (py.__module__, py.__qualname__)
        if ref not in self._alias:
            self._alias[ref] = f"f{len(self._alias)}"
            self.imports.append(f"from {ref[0]} import {ref[1]} as {self._alias[ref]}")
        return self._alias[ref]

    def stamp(self) -> str:
        return " ".join(_digest(mod) for mod in sorted({ref[0] for ref in self._alias} | {__name__}))


def _source(groups: dict[str, list[Call]]) -> str:
    kernels, params = _Kernels(), []
    calls: dict[str, list[str]] = {}
    for group in _GROUP_ORDER:
        lines = []
        for call in groups.get(group, ()):
            name = kernels.alias(call)
            arg = f"a{len(params)}"
            params.append(arg)
            lead = {"inputs": "t, ", "probes": "t, row, ", "late": "tick_t, last_row, "}.get(group, "")
            if call.with_time and not lead:
                lead = "t, " if group in ("sensors", "controller") else "time[0], "
            if group == "safety":  # a check's kernel: True when the run must stop
                lines += [f"if {name}(*{arg}):", f"    return k + 1, {UNSAFE}"]
            elif group == "record":  # the recorder's sample of the step: True when its chunk is full
                lines += [f"if {name}(time[0], rows[cursor[1], 1:], *{arg}):", f"    return k + 1, {OK}"]
            else:
                lines.append(f"{name}({lead}*{arg})")
        calls[group] = lines or ["pass"]

    def block(group, indent):
        return "\n".join(" " * indent + line for line in calls[group])

    extra = "".join(f", {p}" for p in params)
    return f'''"""Generated by leg_testbench.compiled: one runner loop; do not edit."""
# kernels: {kernels.stamp()}
import math
import numpy as np
from numba import njit
from leg_testbench.compiled import mj_step1, mj_step2, limit_drives
{chr(10).join(kernels.imports)}


@njit(cache=True)
def chunk(mp, dp, n, stop_time, check_every, steps0, time, next_tick, period, frame, hold, cmd, perm,
          signals, rows, cursor, offsets, joint_adr, qpos, free_slot, free_actuator, ctrl, qvel, limited,
          drive_tables, noise, warnings, bad, warnings0, python_checks{extra}):
    slot, actuator, dof, peak_torque, peak_power, saturated = drive_tables
    off_cmd, off_sig, off_true, off_probe = offsets[0], offsets[1], offsets[2], offsets[3]
    for k in range(n):
        ticking = time[0] >= next_tick[0] - 1e-9
        for cursor_ in noise:  # a random stream used up (sensors at ticks, a device at any step)
            if cursor_[0] >= cursor_[1]:
                return k, {NEED_NOISE}
        mj_step1(mp, dp)
{block("control", 8)}
        tick_t = -1.0
        if ticking:
            t = time[0]
{block("sensors", 12)}
{block("inputs", 12)}
{block("controller", 12)}
            finite = True
            for i in range(hold.shape[0]):
                x = cmd[perm[i]]
                hold[i] = x
                if not math.isfinite(x):
                    finite = False
            if not finite:
                return k, {BAD_COMMAND}
            next_tick[0] += period
            row = rows[cursor[0]]
            row[0] = t
            row[1:off_cmd] = frame
            row[off_cmd:off_sig] = hold
            row[off_sig:off_true] = signals
            for j in range(joint_adr.shape[0]):
                row[off_true + j] = qpos[joint_adr[j]]
{block("probes", 12)}
            cursor[1] = cursor[0]
            if cursor[0] + 1 < rows.shape[0]:
                cursor[0] += 1
            for j in range(free_slot.shape[0]):
                ctrl[free_actuator[j]] = hold[free_slot[j]]
            tick_t = t
        if limited:
            limit_drives(hold, ctrl, qvel, slot, actuator, dof, peak_torque, peak_power, saturated)
        mj_step2(mp, dp)
{block("post", 8)}
        if time[0] >= next_tick[0] - 1e-9:
{block("before_tick", 12)}
        if tick_t >= 0.0:
            last_row = rows[cursor[1]]
{block("late", 12)}
{block("record", 8)}
        steps = steps0 + k + 1
        if steps % check_every == 0:  # what the runner's check does every ~5 ms, but Python's message
            total = 0
            for b in bad:
                total += warnings[b]
            if total > warnings0:
                return k + 1, {DIVERGED}
{block("safety", 12)}
            if python_checks:
                return k + 1, {OK}
        if time[0] >= stop_time:
            return k + 1, {OK}
    return n, {OK}
'''


_DIGESTS: dict[str, str] = {}


def _digest(module: str) -> str:
    """A short digest of a module's source file."""
    if module not in _DIGESTS:
        path = getattr(sys.modules.get(module), "__file__", None)
        _DIGESTS[module] = hashlib.sha256(Path(path).read_bytes()).hexdigest()[:12] if path else "?"
    return _DIGESTS[module]


def repeat(calls):
    """A compiled function ``run(n, t)`` that makes ``calls`` n times in one loop, as the compiled loop
    makes them (what ``bench`` times a tick's parts with, without a Python dispatch per call)."""
    kernels, lines = _Kernels(), []
    for k, call in enumerate(calls):
        lines.append(f"        {kernels.alias(call)}({'t, ' if call.with_time else ''}*a{k})")
    extra = "".join(f", a{k}" for k in range(len(calls)))
    source = f'''"""Generated by leg_testbench.compiled: calls repeated for bench; do not edit."""
# kernels: {kernels.stamp()}
from numba import njit
{chr(10).join(kernels.imports)}


@njit(cache=True)
def repeat(n, t{extra}):
    for _ in range(n):
{chr(10).join(lines) or "        pass"}
'''
    key = "r" + hashlib.sha256(source.encode()).hexdigest()[:15]
    if key not in _LOOPS:
        _LOOPS[key] = _load(source, key, "repeat")
    fn, args = _LOOPS[key], tuple(call.args for call in calls)
    return lambda n, t=0.0: fn(n, t, *args)


def _load(source: str, key: str, entry: str = "chunk"):
    name = f"leg_testbench_loop_{key}"
    for folder in (cache_dir(), Path(tempfile.gettempdir()) / f"leg_testbench_loops_{os.getuid()}"):
        try:
            folder.mkdir(parents=True, exist_ok=True)
            path = folder / f"{name}.py"
            if not path.exists() or path.read_text() != source:
                tmp = folder / f".{name}.{os.getpid()}.tmp"
                tmp.write_text(source)
                os.replace(tmp, path)  # atomic: parallel test workers may write the same loop
            break
        except OSError:
            continue
    else:
        raise RuntimeError("no writable folder for the compiled loop")
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return getattr(module, entry)


@dataclass(frozen=True)
class CompiledController:
    """A controller's compiled form: its ``calls`` (run in order at each tick) read the frame they
    were bound to and write ``command`` (float64, in ``command_names`` order) and ``signals`` (its
    ``signals()`` values in key order)."""

    calls: tuple[Call, ...]
    command_names: tuple[str, ...]
    command: np.ndarray
    signals: np.ndarray
    sync: object = None  # called when the loop hands back to Python: the controller's Python state from its arrays


class CompiledRun:
    """The bound chunk kernel of one run; :meth:`advance` runs up to ``n`` physics steps.

    ``next_tick`` (1,) and ``cursor`` (2,: the next trace row, the last row written) are the runner's
    tick time and row count, shared with the kernel. Random streams drawn ahead in blocks (sensor
    noise, a device's or a probe's) are (cursor, refill) pairs, a cursor (next row, rows drawn) that
    the loop checks before each step. ``valid_until``: the loop hands back to Python once a step ends
    at or after it; ``syncs`` then give the parts' Python state from their arrays; ``python_checks``:
    a safety check only Python can make, so chunks end at every check; ``groups``: the calls by group;
    ``records``: the loop takes the recorder's samples (a chunk ends when its buffer is full, not at
    every sample)."""

    def __init__(self, chunk, pointers: tuple, time: np.ndarray, period: float, cursor: np.ndarray, tail: tuple,
                 parts: tuple, streams: tuple, valid_until: float, syncs: tuple, python_checks: bool, groups: dict,
                 records: bool = False):
        self._chunk, self._pointers, self._time, self._period = chunk, pointers, time, period
        self._tail, self._parts, self._streams = tail, parts, streams
        self.next_tick, self.cursor = np.zeros(1), cursor
        self.valid_until, self.syncs, self.python_checks, self.groups = valid_until, syncs, python_checks, groups
        self.records = records

    def sync(self) -> None:
        """The parts' Python state from their arrays (before Python steps again, and after the run)."""
        for fn in self.syncs:
            fn()

    def refill(self) -> None:
        """Draw the next block of every random stream whose block is used up."""
        for cursor, refill in self._streams:
            if cursor[0] >= cursor[1]:
                refill()

    def advance(self, steps0: int, n: int, stop_time: float, check_every: int) -> tuple[int, int]:
        """(steps done, why it stopped: OK, NEED_NOISE, BAD_COMMAND, DIVERGED or UNSAFE)."""
        mp, dp = self._pointers
        k, code = self._chunk(mp, dp, n, stop_time, check_every, steps0, self._time, self.next_tick,
                              self._period, *self._tail, *self._parts)
        return int(k), int(code)


# what each compiled form stands for: a part whose Python method is overridden (on the instance, or in
# a subclass below the class that gives the compiled form) runs in the Python loop
_STANDS_FOR = {"compiled_control": ("control",), "compiled_post_step": ("post_step",),
               "compiled": ("read", "step", "signals")}


def own_compiled_form(part, method: str) -> bool:
    """True when ``part.method`` is the compiled form of the Python methods it would run instead: not
    overridden on the instance (a user's ``inner.step = mine``) nor in a subclass below the class that
    defines ``method`` (a user's class derived from a shipped one)."""
    cls = type(part)
    owner = next((c for c in cls.__mro__ if method in vars(c)), None)
    if owner is None:
        return False
    for name in _STANDS_FOR[method]:
        if name in getattr(part, "__dict__", {}):
            return False
        definer = next((c for c in cls.__mro__ if name in vars(c)), None)
        if definer is not None and definer is not owner and issubclass(definer, owner):
            return False
    return True


@dataclass(frozen=True)
class Form:
    """A part's compiled form with more than calls: the random streams it draws ahead in blocks
    ((cursor, refill) pairs, a cursor int64 (next row, rows drawn) that its kernel advances), and the
    sim time from which it no longer holds (a routing change at 10 s: the loop hands back to Python
    there and asks again)."""

    calls: tuple[Call, ...]
    streams: tuple = ()
    valid_until: float = math.inf
    sync: object = None  # called when the loop hands back to Python: the part's Python state from its arrays


class _Later:
    """What a part returns for "not yet" (a controller before its start-up, a change due now): the
    runner steps in Python and asks again at its next check."""

    def __repr__(self) -> str:
        return "LATER"


LATER = _Later()


class _Unavailable(Exception):
    def __init__(self, later: bool):
        self.later = later


def _calls(part, method: str, *args):
    if not own_compiled_form(part, method):
        raise _Unavailable(False)
    out = getattr(part, method)(*args)
    if out is None or out is LATER:
        raise _Unavailable(out is LATER)
    return out


def build(runner, model: mujoco.MjModel, data: mujoco.MjData, post, before_tick) -> tuple[CompiledRun | None, bool]:
    """(the compiled loop for this runner's parts or None, whether to ask again later): None when a part
    has no compiled form (for good, or LATER: not yet)."""
    if not AVAILABLE:
        return None, False
    try:
        return _build(runner, model, data, post, before_tick), False
    except _Unavailable as why:
        return None, why.later


def _build(runner, model, data, post, before_tick) -> CompiledRun:
    from .sim import _BAD_STATE_IDX  # sim imports this module

    groups: dict[str, list[Call]] = {g: [] for g in _GROUP_ORDER}
    streams, until, syncs = [], [math.inf], []

    def add(group, calls):
        if isinstance(calls, Form):
            streams.extend(calls.streams)
            until.append(calls.valid_until)
            if calls.sync is not None:
                syncs.append(calls.sync)
            calls = calls.calls
        groups[group] += calls

    controller = _calls(runner.controller, "compiled", runner.frame.values)  # first: a user's has none
    if set(controller.command_names) != set(runner.command_names) or len(controller.signals) != len(
            runner._signal_keys):
        raise _Unavailable(False)  # not the commands or signals the runner checked at reset: Python's checks apply
    sensor_calls, noise, refill = _calls(runner.sensors, "compiled", data, runner._sensor_values)
    streams.append((noise, refill))
    groups["sensors"] += sensor_calls
    for group, parts, method in (("control", runner.devices, "compiled_control"),
                                 ("post", post, "compiled_post_step"),
                                 ("before_tick", before_tick, "compiled_post_step")):
        for part in parts:
            add(group, _calls(part, method, model, data))
    values = runner.frame.values
    for source, where in runner._input_slices:
        add("inputs", _calls(source, "compiled", model, data, values[where]))
    for group, slots in (("probes", runner._probe_slices), ("late", runner._late_probes)):
        for probe, (start, stop) in slots:
            add(group, _calls(probe, "compiled", model, data, start, stop))
    groups["controller"] += controller.calls
    safety = runner.safety
    checks = None
    if safety is not None and getattr(safety, "compiled", None) is not None:
        checks = safety.compiled(model, data)
    python_checks = safety is not None and checks is None  # the loop stops at every check for Python's
    groups["safety"] += checks or ()
    record = runner.recorder.compiled(data) if runner.recorder is not None else None
    if record is not None:
        groups["record"].append(record)
    if controller.sync is not None:
        syncs.append(controller.sync)
    perm = np.array([controller.command_names.index(n) for n in runner.command_names], dtype=np.int64)
    drives = runner.drives
    lim = drives.limited
    tables = (np.array([x[0] for x in lim], dtype=np.int64), np.array([x[1] for x in lim], dtype=np.int64),
              np.array([x[2] for x in lim], dtype=np.int64), np.array([x[3] for x in lim], dtype=float),
              np.array([x[4] for x in lim], dtype=float), drives.saturated_steps)
    offsets = np.array([runner._off_cmd, runner._off_sig, runner._off_true, runner._off_probe], dtype=np.int64)
    cursor = np.zeros(2, dtype=np.int64)
    tail = (values, runner.hold, controller.command, perm, controller.signals, runner._rows, cursor, offsets,
            runner._joint_qpos.astype(np.int64), data.qpos, drives._free_slots.astype(np.int64),
            drives._free_ids.astype(np.int64), data.ctrl, data.qvel, len(lim) > 0, tables,
            tuple(c for c, _ in streams), runner._warnings, _BAD_STATE_IDX.astype(np.int64),
            int(runner._warnings0), python_checks)
    parts = tuple(call.args for g in _GROUP_ORDER for call in groups[g])
    return CompiledRun(loop_for(groups), (np.uintp(model._address), np.uintp(data._address)), time_view(data),
                       float(runner._period), cursor, tail, parts, tuple(streams), min(until), tuple(syncs),
                       python_checks, groups, record is not None)
