"""Ground reaction force, moment and centre of pressure per foot, from MuJoCo's contacts.

Conventions
-----------
* ``force[k]``: total force that the ground exerts ON foot k (the ground reaction), world frame [N];
  a foot standing still reads Fz = +m g.
* ``moment[k]``: moment of those contact forces (plus the contacts' torsional/rolling torques for
  condim 4/6) about the WORLD ORIGIN, world frame [N·m].
* ``cop[k]``: centre of pressure on the ground plane z = ``ground_z``: the point P on that plane
  about which the reaction has no horizontal moment,
  ``P_x = (z0 Fx - My) / Fz``, ``P_y = (z0 Fy + Mx) / Fz`` (moments about the origin); NaN while
  Fz < ``fz_min``.
* ``free_moment[k]``: vertical moment about the CoP, ``Tz = Mz - (P_x Fy - P_y Fx)`` [N·m].

MuJoCo's ``mj_contactForce`` gives a contact's force in the contact frame (``data.contact.frame``
rows: normal, tangent 1, tangent 2; the normal points from geom1 to geom2), as the force that geom1
exerts on geom2. So the reaction on the foot is ``+frame.T @ f`` when the foot is geom2 and its
negative when the foot is geom1.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence

import mujoco
import numpy as np

from .errors import BadInput

__all__ = ["ContactSensor", "subtree_geoms"]


def subtree_geoms(model: mujoco.MjModel, body: int | str) -> list[int]:
    """Geom ids of a body and all its descendants."""
    b = _body_id(model, body)
    inside = np.zeros(model.nbody, dtype=bool)
    inside[b] = True
    for i in range(b + 1, model.nbody):  # parents come before children
        inside[i] = inside[model.body_parentid[i]]
    return [g for g in range(model.ngeom) if inside[model.geom_bodyid[g]]]


def _body_id(model: mujoco.MjModel, body: int | str) -> int:
    if isinstance(body, str):
        b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
        if b < 0:
            raise BadInput(f"no body {body!r} in the model")
        return b
    b = int(body)
    if not 0 <= b < model.nbody:
        raise BadInput(f"body id {b} out of range 0..{model.nbody - 1}")
    return b


class ContactSensor:
    """Per-foot contact GRF, moment and CoP, world frame.

    ``foot_geoms``: foot name -> list of geom ids, or a body name/id (all geoms of its subtree).
    ``ground_geoms``: count only contacts with these geoms (e.g. ``Treadmill.ground_geoms()``);
    None counts a foot's contacts with any geom outside that foot.

    :meth:`read` refills preallocated arrays (``force``, ``moment``, ``cop``, ``free_moment``,
    ``ncontacts``; row k is foot ``names[k]``) and returns the same dict every time, name ->
    ``(force_row, cop_row)`` views into them: copy what you keep.
    """

    def __init__(self, model: mujoco.MjModel, foot_geoms: Mapping[str, Iterable[int] | int | str],
                 ground_geoms: Sequence[int] | None = None, *, ground_z: float = 0.0,
                 fz_min: float = 1e-3):
        if not foot_geoms:
            raise BadInput("ContactSensor needs at least one foot")
        self.model = model
        self.names = tuple(foot_geoms)
        n = len(self.names)
        # geom -> foot index; one extra slot so that geom id -1 (flex contacts) maps to "none"
        self._foot_of = np.full(model.ngeom + 1, -1, dtype=np.int64)
        self.geoms: dict[str, tuple[int, ...]] = {}
        for k, name in enumerate(self.names):
            spec = foot_geoms[name]
            geoms = subtree_geoms(model, spec) if isinstance(spec, (str, int, np.integer)) else [int(g) for g in spec]
            if not geoms:
                raise BadInput(f"foot {name!r} has no geoms")
            for g in geoms:
                if not 0 <= g < model.ngeom:
                    raise BadInput(f"foot {name!r}: geom id {g} out of range 0..{model.ngeom - 1}")
                if self._foot_of[g] >= 0 and self._foot_of[g] != k:
                    raise BadInput(f"geom {g} belongs to two feet")
                self._foot_of[g] = k
            self.geoms[name] = tuple(geoms)
        self._ground = None
        if ground_geoms is not None:
            self._ground = np.zeros(model.ngeom + 1, dtype=bool)
            for g in ground_geoms:
                if not 0 <= int(g) < model.ngeom:
                    raise BadInput(f"ground geom id {g} out of range 0..{model.ngeom - 1}")
                self._ground[int(g)] = True
        self.ground_z = float(ground_z)
        self.fz_min = float(fz_min)
        self.wrench = np.zeros((n, 6))  # [force | moment about the origin], one buffer
        self.force = self.wrench[:, :3]
        self.moment = self.wrench[:, 3:]
        self._cop_free = np.zeros((n, 4))  # [cop | free moment]
        self._cop_free[:, :3] = np.nan
        self.cop = self._cop_free[:, :3]
        self.free_moment = self._cop_free[:, 3]
        self.ncontacts = np.zeros(n, dtype=np.int64)
        # Python lists for the per-contact loop (faster than numpy scalar indexing)
        self._foot_list = self._foot_of.tolist()
        self._ground_list = None if self._ground is None else self._ground.tolist()
        self._f6 = np.zeros(6)
        self._out = {name: (self.force[k], self.cop[k]) for k, name in enumerate(self.names)}

    def read(self, data: mujoco.MjData) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        n = len(self.names)
        acc = [[0.0, 0.0, 0.0, 0.0, 0.0, 0.0] for _ in range(n)]
        counts = [0] * n
        ncon = data.ncon
        if ncon:
            con = data.contact
            foot_of, ground = self._foot_list, self._ground_list
            g1s, g2s, efc = con.geom1.tolist(), con.geom2.tolist(), con.efc_address.tolist()
            frame = pos = None
            model, f6, contact_force = self.model, self._f6, mujoco.mj_contactForce
            for i in range(ncon):
                g1, g2 = g1s[i], g2s[i]
                k1, k2 = foot_of[g1], foot_of[g2]  # index -1 (flex) hits the sentinel slot
                if ground is None:
                    on2 = k2 >= 0 and k2 != k1
                    on1 = k1 >= 0 and k1 != k2
                else:
                    on2 = k2 >= 0 and ground[g1]
                    on1 = k1 >= 0 and ground[g2]
                if not (on1 or on2) or efc[i] < 0:
                    continue
                if frame is None:
                    frame, pos = con.frame.tolist(), con.pos.tolist()
                contact_force(model, data, i, f6)
                fn, ft1, ft2, tn, tt1, tt2 = f6.tolist()
                r0, r1, r2, r3, r4, r5, r6, r7, r8 = frame[i]
                # world vector = f_local @ frame (rows: normal, t1, t2): the force on geom2
                fx = fn * r0 + ft1 * r3 + ft2 * r6
                fy = fn * r1 + ft1 * r4 + ft2 * r7
                fz = fn * r2 + ft1 * r5 + ft2 * r8
                px, py, pz = pos[i]
                mx = py * fz - pz * fy + tn * r0 + tt1 * r3 + tt2 * r6
                my = pz * fx - px * fz + tn * r1 + tt1 * r4 + tt2 * r7
                mz = px * fy - py * fx + tn * r2 + tt1 * r5 + tt2 * r8
                if on2:  # the foot is geom2: the reaction on it is +
                    a = acc[k2]
                    a[0] += fx; a[1] += fy; a[2] += fz; a[3] += mx; a[4] += my; a[5] += mz  # noqa: E702
                    counts[k2] += 1
                if on1:  # the foot is geom1: -
                    a = acc[k1]
                    a[0] -= fx; a[1] -= fy; a[2] -= fz; a[3] -= mx; a[4] -= my; a[5] -= mz  # noqa: E702
                    counts[k1] += 1
        z0, fz_min, nan = self.ground_z, self.fz_min, math.nan
        cops = []
        for fx, fy, fz, mx, my, mz in acc:
            if fz >= fz_min:
                cx = (z0 * fx - my) / fz
                cy = (z0 * fy + mx) / fz
                cops.append((cx, cy, z0, mz - (cx * fy - cy * fx)))
            else:
                cops.append((nan, nan, nan, 0.0))
        self.wrench[...] = acc
        self._cop_free[...] = cops
        self.ncontacts[...] = counts
        return self._out

    def foot(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(force, cop) of one foot from the last :meth:`read` (views)."""
        try:
            return self._out[name]
        except KeyError:
            raise KeyError(f"no foot {name!r}; feet: {list(self.names)}") from None
