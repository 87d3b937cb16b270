"""Generate ``coman.xml`` from ``coman_links.csv`` (the public COMAN URDF, see README.md).

    /work/venv/bin/python models/coman/generate.py        # rewrites models/coman/coman.xml

The package reads only the generated XML at run time; this script and the CSV are the record of
where every figure came from. What the CSV gives is copied as is: the kinematic tree, joint origins
(``origin_xyz``/``origin_rpy`` in the parent link frame), joint axes, limits, link masses, COMs and
inertias about the COM, and the flat foot box. What it does not give is marked ESTIMATE here and in
README.md: the primitive shapes of the links (the URDF uses STL meshes, not shipped), the SEA motor
side (rotor, spring) and the actuator gains; the rig (experiments/coman/rig.py) sets those from its
``--set`` parameters before compiling, the numbers written here are the defaults.

Structure (23 DOF as in the seed, §II-A):
* waist 3 (WaistLat, WaistSag, WaistYaw), legs 2 x 6, arms 2 x 4 (ShSag, ShLat, ShYaw, Elbj);
* the forearm/wrist links of the configured URDF (ForearmPlate, Wrj1, Wrj2) are welded: the seed's
  23-DOF robot has no wrist DOFs, but the links carry mass (2 x 1.25 kg);
* accessories of the configured URDF (Xtion camera 0.59 kg, two SoftHands 2 x 0.3 kg) are bodies
  with class ``accessory``; the rig removes them unless ``--set accessories=true``;
* the six sagittal leg joints (HipSag, KneeSag, AnkSag) are series elastic: a rotor body
  ``<J>_rotor`` (hinge on the same axis, on the parent link; reflected rotor inertia as armature)
  coupled to the link joint ``<J>`` by the fixed tendon ``<J>_spring`` (length q_rotor - q_link,
  stiffness k). The PI torque loop is device physics (``leg_testbench.sea``);
* F/T sensors: body ``<s>_leg_ft`` (massless, welded below the ankle at the URDF's l_leg_ft frame,
  z = -0.065 m) carries the foot box, so the MuJoCo force/torque sensors at its site read the whole
  ground reaction.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

HERE = Path(__file__).resolve().parent
CSV = HERE / "coman_links.csv"
OUT = HERE / "coman.xml"

SEA_JOINTS = ("RHipSag", "RKneeSag", "RAnkSag", "LHipSag", "LKneeSag", "LAnkSag")
WELDED_JOINTS = {"LForearmPlate", "LWrj1", "LWrj2", "RForearmPlate", "RWrj1", "RWrj2"}
ACCESSORY_LINKS = {"Xtion_body", "Xtion_cam_body", "RSoftHand", "LSoftHand"}
# The URDF's Xtion_body inertia violates the triangle inequality (iyy + izz < ixx: 0.009 + 0.00051 <
# 0.01); izz is raised to the smallest value that makes it physical (an accessory, off by default).
INERTIA_FIX = {"Xtion_body": {"izz": 0.0011}}
SKIP_LINKS = {"world", "base_link", "camera_link", "gaze"}  # frames only

# Defaults written into the XML (the rig overrides them from its parameters); ESTIMATES, README.md.
SEA_STIFFNESS = 300.0  # N m/rad
SEA_SPRING_DAMPING = 0.5  # N m s/rad
ROTOR_INERTIA = 0.1  # kg m^2, link side (rotor + wave generator ~1e-5 kg m^2 x 100^2)
JOINT_DAMPING = 3.0  # URDF <dynamics damping="3.0"/>
TORQUE_LIMIT = 50.0  # URDF effort (a placeholder: "Velocity and effort limits are fake!")
POSITION_KP = 1000.0  # N m/rad, stiff position servos
POSITION_KV = 10.0  # N m s/rad
STAND_Z = 0.09 + 0.201 + 0.1234 + 0.1024  # sole -> waist origin, straight legs (URDF origins)

# ESTIMATE: primitive shapes per link, in the link frame (visual + collision for the belt).
# (type, attributes). "fromto" capsules run between joint origins of the CSV where possible.
SHAPES = {
    "Waist": [("box", 'size="0.05 0.09 0.045" pos="-0.02 0 0.045"')],
    "DWL": [("cylinder", 'size="0.04 0.03" pos="0 0 0.02"', "visual")],
    "DWS": [("sphere", 'size="0.04"', "visual")],
    "DWYTorso": [("box", 'size="0.07 0.1 0.115" pos="-0.03 0 0.095"'),
                 ("box", 'size="0.055 0.06 0.03" pos="-0.025 0 0.2365"')],  # head shell: top 0.2665 -> 0.95 m
    "Xtion_body": [("capsule", 'size="0.012" fromto="0.02 0 0.21 0.06 0 0.57"', "accessory")],
    "Xtion_cam_body": [("box", 'size="0.02 0.09 0.02" pos="0 0 0.0225"', "accessory")],
    "HipMot": [("cylinder", 'size="0.045 0.03" pos="0 {y2} 0" euler="1.5708 0 0"')],
    "ThighUpLeg": [("capsule", 'size="0.045" fromto="0 0 -0.02 0 0 -0.09"')],
    "ThighLowLeg": [("capsule", 'size="0.045" fromto="0 0 -0.01 0 0 -0.11"')],
    # devices.md §1.2: the URDF's simple collision of Leg3 (shin) is a cylinder r = 0.0609, l = 0.180
    "LowLeg": [("cylinder", 'size="0.0609 0.09" pos="0 0 -0.1005"')],
    "Footmot": [("sphere", 'size="0.035"', "visual")],
    "Foot": [("cylinder", 'size="0.035 0.04" euler="1.5708 0 0"', "visual")],
    "Shp": [("sphere", 'size="0.045" pos="0 {y4} 0"')],
    "Shr": [("cylinder", 'size="0.038 0.03" pos="0 0 -0.01"', "visual")],
    "Shy": [("capsule", 'size="0.037" fromto="0 0 -0.01 0.015 0 -0.125"')],
    "Elb": [("sphere", 'size="0.035"')],
    "Forearm": [("capsule", 'size="0.032" fromto="0 0 -0.01 0 0 -0.08"')],
    "WrMot2": [("sphere", 'size="0.028"', "visual")],
    "WrMot3": [("box", 'size="0.02 0.025 0.015"', "visual")],
    "SoftHand": [("box", 'size="0.015 0.045 0.055" pos="0 0 -0.05"', "accessory")],
}


def f(x: float) -> str:
    return f"{x:.10g}"


def vec(text: str) -> list[float]:
    return [float(v) for v in text.split()]


def load_rows() -> list[dict]:
    with CSV.open() as fh:
        return list(csv.DictReader(fh))


def shape_key(link: str) -> str | None:
    if link in SHAPES:
        return link
    for prefix in ("R", "L"):
        if link.startswith(prefix) and link[1:] in SHAPES:
            return link[1:]
    return None


def side_sign(link: str) -> float:
    return -1.0 if link.startswith("R") else 1.0


def geoms_for(link: str, indent: str) -> list[str]:
    key = shape_key(link)
    if key is None:
        return []
    s = side_sign(link)
    out = []
    for i, item in enumerate(SHAPES[key]):
        kind, attrs = item[0], item[1].format(y2=f(s * 0.02), y4=f(s * 0.035))
        cls = item[2] if len(item) > 2 else "link"
        out.append(f'{indent}<geom name="{link}_g{i}" class="{cls}" type="{kind}" {attrs}/>')
    return out


def generate() -> str:
    rows = load_rows()
    by_link = {r["link"]: r for r in rows}
    children: dict[str, list[dict]] = {}
    for r in rows:
        children.setdefault(r["parent_link"], []).append(r)
    lines: list[str] = []

    def inertial(r: dict, indent: str) -> None:
        if not r["mass"]:
            return
        com = vec(r["com_xyz"]) if r["com_xyz"] else [0.0, 0.0, 0.0]
        fix = INERTIA_FIX.get(r["link"], {})
        I = [float(fix.get(k, r[k])) for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")]
        lines.append(f'{indent}<inertial pos="{" ".join(f(v) for v in com)}" mass="{f(float(r["mass"]))}" '
                     f'fullinertia="{" ".join(f(v) for v in I)}"/>')

    def body(r: dict, depth: int) -> None:
        link = r["link"]
        ind = "  " * depth
        if link in SKIP_LINKS or link == "imu_link" or not r["mass"]:
            return  # frame-only links are written as sites by their parent (below)
        pos = " ".join(f(v) for v in vec(r["origin_xyz"]))
        rpy = vec(r["origin_rpy"])
        euler = f' euler="{" ".join(f(v) for v in rpy)}"' if any(rpy) else ""
        cls = ' childclass="accessory"' if link in ACCESSORY_LINKS else ""
        jname = r["parent_joint"]
        welded = jname in WELDED_JOINTS
        note = f"  <!-- URDF joint {jname} ({r['joint_type']}{', welded: not one of the 23 DOF' if welded else ''}) -->"
        lines.append(f'{ind}<body name="{link}" pos="{pos}"{euler}{cls}>{note}')
        inner = ind + "  "
        inertial(r, inner)
        if r["joint_type"] == "revolute" and not welded:
            jcls = "sea" if jname in SEA_JOINTS else "stiff"
            lines.append(f'{inner}<joint name="{jname}" class="{jcls}" axis="{" ".join(f(v) for v in vec(r["axis"]))}" '
                         f'range="{f(float(r["lower"]))} {f(float(r["upper"]))}"/>')
        lines.extend(geoms_for(link, inner))
        if link in ("LFoot", "RFoot"):
            s = link[0].lower()
            sole = vec(by_link[f"{s}_sole"]["origin_xyz"])
            toe = vec(by_link[f"{s}_toe"]["origin_xyz"])
            ft = vec(by_link[f"{s}_leg_ft"]["origin_xyz"])
            lines.append(f'{inner}<site name="{s}_ankle" size="0.008"/>')
            lines.append(f'{inner}<site name="{s}_sole" pos="{" ".join(f(v) for v in sole)}" size="0.008"/>')
            lines.append(f'{inner}<site name="{s}_toe" pos="{f(sole[0] + toe[0])} 0 {f(sole[2])}" size="0.008"/>')
            # F/T sensor body: massless, welded; it carries the foot box (CSV: box 0.2 0.1 0.04 at 0.03 0 -0.07)
            lines.append(f'{inner}<body name="{s}_leg_ft" pos="{" ".join(f(v) for v in ft)}">  <!-- URDF {s}_leg_ft_joint (fixed): 6-axis F/T -->')
            lines.append(f'{inner}  <site name="{s}_leg_ft" size="0.01" rgba="0 0.6 1 1"/>')
            lines.append(f'{inner}  <geom name="{s}_foot" class="foot" size="0.1 0.05 0.02" pos="0.03 0 {f(-0.07 - ft[2])}"/>')
            for corner in ("upper_right", "upper_left", "lower_right", "lower_left"):
                c = vec(by_link[f"{s}_foot_{corner}_link"]["origin_xyz"])
                lines.append(f'{inner}  <site name="{s}_foot_{corner}" pos="{f(c[0] + sole[0])} {f(c[1] + sole[1])} '
                             f'{f(c[2] + sole[2] - ft[2])}" size="0.005"/>')
            lines.append(f"{inner}</body>")
        for child in children.get(link, []):
            if child["parent_joint"] in SEA_JOINTS:
                j = child["parent_joint"]
                lines.append(f'{inner}<body name="{j}_rotor" pos="{" ".join(f(v) for v in vec(child["origin_xyz"]))}">'
                             f"  <!-- SEA motor side of {j} (ESTIMATE, README.md) -->")
                lines.append(f'{inner}  <inertial pos="0 0 0" mass="1e-6" diaginertia="1e-10 1e-10 1e-10"/>')
                lines.append(f'{inner}  <joint name="{j}_rotor" class="rotor" axis="{" ".join(f(v) for v in vec(child["axis"]))}"/>')
                lines.append(f"{inner}</body>")
            body(child, depth + 1)
        lines.append(f"{ind}</body>")

    waist = by_link["Waist"]
    lines.append(f'    <body name="Waist" pos="0 0 {f(STAND_Z + 0.002)}" childclass="coman">'
                 f"  <!-- URDF base_link = Waist (base_joint fixed); sole at z = 0.002 with straight legs -->")
    lines.append('      <freejoint name="root"/>')
    lines.append('      <site name="waist" size="0.01"/>')
    inertial(waist, "      ")
    lines.extend(geoms_for("Waist", "      "))
    imu = by_link["imu_link"]
    lines.append(f'      <body name="imu_link" pos="{" ".join(f(v) for v in vec(imu["origin_xyz"]))}" '
                 f'euler="{" ".join(f(v) for v in vec(imu["origin_rpy"]))}">  <!-- URDF imu_joint (fixed) -->')
    inertial(imu, "        ")
    lines.append('        <site name="imu" size="0.01" rgba="1 0.5 0 1"/>')
    lines.append("      </body>")
    for child in children["Waist"]:
        if child["parent_joint"] in SEA_JOINTS:
            j = child["parent_joint"]
            lines.append(f'      <body name="{j}_rotor" pos="{" ".join(f(v) for v in vec(child["origin_xyz"]))}">'
                         f"  <!-- SEA motor side of {j} (ESTIMATE, README.md) -->")
            lines.append('        <inertial pos="0 0 0" mass="1e-6" diaginertia="1e-10 1e-10 1e-10"/>')
            lines.append(f'        <joint name="{j}_rotor" class="rotor" axis="{" ".join(f(v) for v in vec(child["axis"]))}"/>')
            lines.append("      </body>")
        body(child, 3)
    lines.append("    </body>")
    tree = "\n".join(lines)

    stiff = [r["parent_joint"] for r in rows if r["joint_type"] == "revolute"
             and r["parent_joint"] not in WELDED_JOINTS and r["parent_joint"] not in SEA_JOINTS]
    rng = {r["parent_joint"]: (float(r["lower"]), float(r["upper"])) for r in rows if r["joint_type"] == "revolute"}
    tendons = "\n".join(
        f'    <fixed name="{j}_spring" class="spring">\n      <joint joint="{j}_rotor" coef="1"/>\n'
        f'      <joint joint="{j}" coef="-1"/>\n    </fixed>' for j in SEA_JOINTS)
    acts = ["    <!-- SEA joints: the controller's torque reference (zero gain: it applies no force; the PI loop in",
            "         leg_testbench.sea reads it) and the motor on the rotor, driven by that loop. -->"]
    for j in SEA_JOINTS:
        acts.append(f'    <general name="{j}_torque_ref" joint="{j}" gainprm="0" biasprm="0 0 0" ctrlrange="{f(-TORQUE_LIMIT)} {f(TORQUE_LIMIT)}"/>')
        acts.append(f'    <motor name="{j}_motor" joint="{j}_rotor" ctrlrange="{f(-TORQUE_LIMIT)} {f(TORQUE_LIMIT)}"/>')
    acts.append("    <!-- stiff joints: position servos (ctrl = position reference [rad]) -->")
    for j in stiff:
        lo, hi = rng[j]
        acts.append(f'    <position name="{j}_position" class="servo" joint="{j}" ctrlrange="{f(lo)} {f(hi)}"/>')
    sens = []
    for j in SEA_JOINTS:
        sens.append(f'    <tendonpos name="{j}_deflection" tendon="{j}_spring"/>')
    for s in "lr":
        sens.append(f'    <force name="{s}_leg_ft_force" site="{s}_leg_ft"/>')
        sens.append(f'    <torque name="{s}_leg_ft_torque" site="{s}_leg_ft"/>')
    sens += ['    <gyro name="imu_gyro" site="imu"/>', '    <accelerometer name="imu_acc" site="imu"/>',
             '    <framequat name="imu_quat" objtype="site" objname="imu"/>']

    return f"""<!--
  COMAN (IIT COmpliant huMANoid), 23 DOF. GENERATED by models/coman/generate.py from coman_links.csv
  (the public COMAN URDF, ADVRHumanoids/iit-coman-ros-pkg a16270bc); do not edit by hand.
  Every figure and its source: README.md (model card). Joint conventions are the URDF's (x forward,
  y left, z up; positive pitch about +y: hip extension, knee flexion, ankle plantarflexion).
  Shapes, the SEA motor side and the gains are ESTIMATES (README.md); the rig sets the SEA and servo
  figures from its parameters before compiling.
-->
<mujoco model="coman">
  <compiler angle="radian" autolimits="true" eulerseq="XYZ"/>  <!-- URDF rpy: fixed axes x, y, z -->

  <default>
    <default class="coman">
      <joint type="hinge" damping="{f(JOINT_DAMPING)}"/>
      <!-- masses and inertias come from the URDF <inertial>s only: geoms weigh nothing -->
      <geom contype="0" conaffinity="0" mass="0"/>
      <default class="stiff"/>
      <default class="sea">
        <!-- link side of an SEA joint: its damping is on the motor side -->
        <joint damping="0"/>
      </default>
      <default class="rotor">
        <joint armature="{f(ROTOR_INERTIA)}" damping="{f(JOINT_DAMPING)}" limited="false"/>
      </default>
      <default class="link">
        <!-- visual and collision (with the belt only: contype 1, conaffinity 0, no self-collision) -->
        <geom group="2" contype="1" conaffinity="0" rgba="0.78 0.8 0.84 1"/>
      </default>
      <default class="visual">
        <geom group="2" contype="0" conaffinity="0" rgba="0.25 0.27 0.3 1"/>
      </default>
      <default class="foot">
        <geom type="box" group="2" contype="1" conaffinity="0" rgba="0.2 0.22 0.25 1" friction="1 0.005 0.0001"/>
      </default>
      <default class="accessory">
        <geom group="2" contype="0" conaffinity="0" rgba="0.1 0.1 0.1 1"/>
      </default>
    </default>
    <default class="spring">
      <tendon stiffness="{f(SEA_STIFFNESS)}" damping="{f(SEA_SPRING_DAMPING)}" springlength="0 0"/>
    </default>
    <default class="servo">
      <position kp="{f(POSITION_KP)}" kv="{f(POSITION_KV)}" forcerange="{f(-TORQUE_LIMIT)} {f(TORQUE_LIMIT)}"/>
    </default>
  </default>

  <worldbody>
{tree}
  </worldbody>

  <tendon>
    <!-- SEA springs: length = q_rotor - q_link; torque on the link = k * length -->
{tendons}
  </tendon>

  <actuator>
{chr(10).join(acts)}
  </actuator>

  <sensor>
{chr(10).join(sens)}
  </sensor>
</mujoco>
"""


if __name__ == "__main__":
    OUT.write_text(generate())
    print(f"wrote {OUT}")
