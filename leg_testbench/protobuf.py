"""Foxglove's ``FrameTransforms`` and ``JointStates`` protobuf messages, encoded for a whole recorder
chunk in one numba call (wire format: https://protobuf.dev/programming-guides/encoding).

Building the SDK's message objects costs ~15-30 µs a sample, and a numpy assembly of the bytes
~40 µs a sample on a 40-body robot; these kernels write every field explicitly (zeros too), so any
protobuf reader, Foxglove's included, decodes the same values. A chunk's messages come back as one
byte string and the end of each message in it.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["frame_transforms", "joint_states", "packed_names"]


def packed_names(names: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """UTF-8 names back to back (uint8) and where each starts (int64, one more than names)."""
    raw = [n.encode() for n in names]
    at = np.zeros(len(raw) + 1, dtype=np.int64)
    at[1:] = np.cumsum([len(r) for r in raw])
    return np.frombuffer(b"".join(raw), dtype=np.uint8).copy(), at


@njit(cache=True)
def _varint_size(v):
    n = 1
    while v >= 128:
        v >>= 7
        n += 1
    return n


@njit(cache=True)
def _put_varint(out, at, v):
    while v >= 128:
        out[at] = (v & 0x7F) | 0x80
        v >>= 7
        at += 1
    out[at] = v
    return at + 1


@njit(cache=True)
def _put_text(out, at, tag, text, start, stop):
    """A length-delimited field holding text[start:stop]."""
    out[at] = tag
    at = _put_varint(out, at + 1, stop - start)
    for k in range(start, stop):
        out[at] = text[k]
        at += 1
    return at


@njit(cache=True)
def _put_doubles(out, at, tags, raw):
    """Fixed64 fields: tags[k] then the 8 bytes of double k (raw: their little-endian bytes)."""
    for k in range(tags.shape[0]):
        out[at] = tags[k]
        for b in range(8):
            out[at + 1 + b] = raw[8 * k + b]
        at += 9
    return at


@njit(cache=True)
def _put_stamp(out, at, tag, sec, nsec):
    """A google.protobuf.Timestamp field (seconds = 1, nanos = 2)."""
    out[at] = tag
    out[at + 1] = 2 + _varint_size(sec) + _varint_size(nsec)  # at most 22: one byte
    out[at + 2] = 0x08
    at = _put_varint(out, at + 3, sec)
    out[at] = 0x10
    return _put_varint(out, at + 1, nsec)


_XYZ = np.array([0x09, 0x11, 0x19], dtype=np.uint8)          # Vector3 x, y, z
_XYZW = np.array([0x09, 0x11, 0x19, 0x21], dtype=np.uint8)   # Quaternion x, y, z, w
_STATE = np.array([0x11, 0x19, 0x29], dtype=np.uint8)        # JointState position, velocity, effort


@njit(cache=True)
def _frame_transforms(sec, nsec, xyz, xyzw, parent, names, name_at, xyz_tags, xyzw_tags, out, ends):
    at = 0
    for i in range(sec.shape[0]):
        stamp = 2 + _varint_size(sec[i]) + _varint_size(nsec[i])
        for b in range(xyz.shape[1]):
            nl = name_at[b + 1] - name_at[b]
            size = (2 + stamp) + (1 + _varint_size(parent.shape[0]) + parent.shape[0]) + (
                1 + _varint_size(nl) + nl) + (2 + 27) + (2 + 36)
            out[at] = 0x0A  # FrameTransforms.transforms
            at = _put_varint(out, at + 1, size)
            at = _put_stamp(out, at, 0x0A, sec[i], nsec[i])
            at = _put_text(out, at, 0x12, parent, 0, parent.shape[0])
            at = _put_text(out, at, 0x1A, names, name_at[b], name_at[b + 1])
            out[at], out[at + 1] = 0x22, 27  # translation: Vector3
            at = _put_doubles(out, at + 2, xyz_tags, xyz[i, b])
            out[at], out[at + 1] = 0x2A, 36  # rotation: Quaternion
            at = _put_doubles(out, at + 2, xyzw_tags, xyzw[i, b])
        ends[i] = at


@njit(cache=True)
def _joint_states(sec, nsec, state, names, name_at, tags, out, ends):
    at = 0
    for i in range(sec.shape[0]):
        at = _put_stamp(out, at, 0x0A, sec[i], nsec[i])
        for j in range(state.shape[1]):
            nl = name_at[j + 1] - name_at[j]
            out[at] = 0x12  # JointStates.joints
            at = _put_varint(out, at + 1, 1 + _varint_size(nl) + nl + 27)
            at = _put_text(out, at, 0x0A, names, name_at[j], name_at[j + 1])
            at = _put_doubles(out, at, tags, state[i, j])
        ends[i] = at


def _split(out: np.ndarray, ends: np.ndarray) -> list[bytes]:
    raw = out[:ends[-1]].tobytes() if len(ends) else b""
    starts = [0] + ends[:-1].tolist()
    return [raw[a:b] for a, b in zip(starts, ends.tolist())]


def _stamps(t_ns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    t_ns = np.asarray(t_ns, dtype=np.int64)
    return t_ns // 1_000_000_000, t_ns % 1_000_000_000


def _bytes(values: np.ndarray) -> np.ndarray:
    """(n, m, k) doubles -> (n, m, 8k) uint8, little-endian."""
    v = np.ascontiguousarray(values, dtype="<f8")
    return v.view(np.uint8).reshape(v.shape[:-1] + (8 * v.shape[-1],))


def frame_transforms(t_ns: np.ndarray, xpos: np.ndarray, xquat_xyzw: np.ndarray, parent: str,
                     names: tuple[np.ndarray, np.ndarray]) -> list[bytes]:
    """foxglove.FrameTransforms per row: parent -> each of `names` (``packed_names``), at the
    positions ``xpos`` (n, m, 3) and orientations ``xquat_xyzw`` (n, m, 4)."""
    sec, nsec = _stamps(t_ns)
    text, at = names
    n, m = xpos.shape[:2]
    longest = int(np.max(np.diff(at))) if m else 0
    out = np.empty(n * m * (110 + len(parent.encode()) + longest), dtype=np.uint8)
    ends = np.zeros(n, dtype=np.int64)
    _frame_transforms(sec, nsec, _bytes(xpos), _bytes(xquat_xyzw), np.frombuffer(parent.encode(), np.uint8),
                      text, at, _XYZ, _XYZW, out, ends)
    return _split(out, ends)


def joint_states(t_ns: np.ndarray, position: np.ndarray, velocity: np.ndarray, effort: np.ndarray,
                 names: tuple[np.ndarray, np.ndarray]) -> list[bytes]:
    """foxglove.JointStates per row: name, position, velocity and effort of every joint ((n, m) each)."""
    sec, nsec = _stamps(t_ns)
    text, at = names
    n, m = position.shape
    longest = int(np.max(np.diff(at))) if m else 0
    out = np.empty(n * (24 + m * (40 + longest)), dtype=np.uint8)
    ends = np.zeros(n, dtype=np.int64)
    _joint_states(sec, nsec, _bytes(np.stack([position, velocity, effort], axis=2)), text, at, _STATE, out, ends)
    return _split(out, ends)
