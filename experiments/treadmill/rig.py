"""``treadmill``: the instrumented treadmill alone (``models/common/treadmill.xml``), optionally with
a simple load on the belt.

The load (``load_kg`` > 0) is a box resting on the belt at ``load_x``, held in place along x by a
spring-damper tether to the world (slide joints ``load_x`` and ``load_z``, no rotation): the belt
slides under it, so its weight and the friction on it load the force plate as a standing person's
would, at a known, almost constant centre of pressure. It stands in for "a person on the belt" in
``treadmill-compensation``'s simulated mode (seed 002 §2.2); ``indego-treadmill-compensation`` runs
the same protocol under the ``indego_leg`` wearer walking.
Its figures are estimates, not from a seed.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import math

import mujoco

from leg_testbench.rig import Param, RigDefinition

LOAD_HALF_SIZE = (0.1, 0.1, 0.1)  # m, box half-sizes (estimate)
FOOT_RADIUS = 0.02  # m
TETHER_STIFFNESS = 4000.0  # N/m: μ m g = 196 N at 20 kg moves it ~5 cm (estimate)

PARAMS = (
    Param("load_kg", 0.0, "kg", "mass of a box resting on the belt (0: unloaded treadmill)", 0.0, 200.0),
    Param("load_x", 0.3, "m", "tether anchor of the box along x (walking area is ±0.8 m)", -0.6, 0.6),
)


def edit_spec(spec: mujoco.MjSpec, p: Mapping[str, Any]) -> None:
    mass = float(p["load_kg"])
    if mass <= 0:
        return
    hx, hy, hz = LOAD_HALF_SIZE
    body = spec.worldbody.add_body(name="load", pos=[p["load_x"], 0.0, hz])
    damping = 2.0 * math.sqrt(TETHER_STIFFNESS * mass)  # critically damped tether
    body.add_joint(name="load_x", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1.0, 0.0, 0.0],
                   stiffness=TETHER_STIFFNESS, damping=damping)
    body.add_joint(name="load_z", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0.0, 0.0, 1.0], damping=10.0)
    # the box is a picture; it stands on four small spheres (box-box contacts chatter on a moving belt)
    body.add_geom(name="load", type=mujoco.mjtGeom.mjGEOM_BOX, size=[hx, hy, hz - FOOT_RADIUS], pos=[0, 0, FOOT_RADIUS],
                  mass=mass, contype=0, conaffinity=0, rgba=[0.8, 0.45, 0.2, 1.0])
    for i, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
        body.add_geom(name=f"load_foot{i}", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[FOOT_RADIUS, 0, 0],
                      pos=[sx * (hx - FOOT_RADIUS), sy * (hy - FOOT_RADIUS), FOOT_RADIUS - hz], mass=0.0,
                      contype=0, conaffinity=0)
        # frictionless contact with the belt: with friction the feet chatter on the sliding belt
        # (MuJoCo soft contacts; ~470 N SD in Fz at 1.2 m/s), which no real load would do
        spec.add_pair(geomname1=f"load_foot{i}", geomname2="belt", condim=1)


RIG = RigDefinition(
    name="treadmill",
    scene=Path("common/treadmill.xml"),
    description="instrumented single-belt treadmill alone, optionally with a tethered box on the belt",
    params=PARAMS,
    edit_spec=edit_spec,
    control_period=0.01,
    bench_experiment="treadmill-compensation",
)
