"""Writes ``models/biped_planar.xml`` from Table I (``optimise.parameters``) with dm_control's mjcf.

A build tool above both halves: it reads the robot's parameters from the optimiser's package
and writes the judge's model, at build time (``make model``); the validator itself loads the
committed XML and imports nothing of the optimiser. ``tests/test_model_builder.py`` fails when
the committed XML is stale. The contact settings are the judge's: they are chosen by its
plan-free model checks (``validate.model_check``), never by a plan.

MuJoCo model, body tree and coordinates
---------------------------------------
World: x forward, z up (the paper's y is MuJoCo's z); the robot moves in the x-z plane.

::

    trunk  (root, origin at the hip)  joints: root_x (slide x), root_z (slide z),
    |                                          root_pitch (hinge 0 -1 0) = q5
    +- thigh1  hinge hip1   = q2 - q5      +- thigh2  hinge hip2   = q3 - q5
       +- shin1  hinge knee1 = q1 - q2        +- shin2  hinge knee2 = q4 - q3
          +- foot1 hinge ankle1 = qf1 - q1       +- foot2 hinge ankle2 = qf2 - q4

so ``qpos = [x, y, q5, hip1, knee1, ankle1, hip2, knee2, ankle2]`` with x, y the hip's position
(``validate.coordinates`` holds the map). Every hinge axis is ``0 -1 0``, which makes a positive
MuJoCo angle counterclockwise in the paper's picture (docs/conventions.md). At qpos = 0 every link
hangs or stands vertical and the feet are flat; the keyframe ``stand`` lifts the hip to
l1 + l2 + H_f so that both soles rest exactly on the floor.

The legs are drawn 0.1 m either side of the sagittal plane (y = +-0.1): an offset along the
hinge axes changes no planar inertia or moment arm.

Mass properties are explicit ``inertial`` elements (``inertiafromgeom="false"``): geoms carry
no mass. Only the pitch inertia (about y) matters in the plane; the two out-of-plane principal
moments are set equal to it, which MuJoCo accepts and which no planar motion feels.

Contact
-------
The floor and the feet both carry friction mu = 0.7 (MuJoCo takes the larger of the two) and the
same solref / solimp (MuJoCo mixes the two geoms'). Every robot geom can touch the floor (so a
fall is seen as a non-sole contact), none can touch another robot geom. Contact settings, chosen
for stiff, non-slipping contact:

- ``timestep`` 1 ms and ``implicitfast``: stable with stiff contacts and PD gains;
- elliptic friction cones with ``impratio`` 10: makes the friction constraint much harder than the
  normal one, which suppresses the creep that soft MuJoCo friction otherwise shows;
- ``solref`` (0.005, 1): a 5 ms critically damped contact, stiff yet resolved by a 1 ms step;
- ``solimp`` (0.6, 0.95, 0.001): impedance 0.6 at zero penetration, rising to MuJoCo's default
  0.95 from 1 mm (MuJoCo's default width and shape). Chosen by the model's plan-free contact
  checks (``model_check``) under the robot's servo, as the largest impedance at zero
  penetration, in steps of 0.1 from MuJoCo's default 0.9, with which all pass at every delay of
  ``model_check.CHECK_DELAYS``: a stiffer onset lets a pressed toe lift and slide while its foot
  pivots. The lower the impedance at zero penetration, the deeper a lightly loaded corner sits,
  and the less it can rise through zero between two steps (docs/validation.md).

Actuators: six ``general`` actuators in the torque order ``[ankle1, knee1, hip1, hip2, knee2,
ankle2]`` with unit gain, zero bias and ``forcerange`` at the Table IV torque limits: motors, which apply
ctrl as torque (the validator's servo computes every torque outside MuJoCo).
No armature, joint damping, friction loss or joint limits: the analytic model has none.

Sites on each foot: ``heel{i}``, ``toe{i}`` and ``sole{i}`` (the ankle's projection on the sole).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")  # dm_control must not try to open a window

from dm_control import mjcf  # noqa: E402

from optimise.parameters import DEFAULT_ROBOT, JOINT_NAMES, RobotParameters  # noqa: E402

REPO_ROOT = Path(__file__).resolve().parents[1]
MODEL_PATH = REPO_ROOT / "models" / "biped_planar.xml"

TIMESTEP = 0.001            # s: resolves the 5 ms contact time constant with 5 steps
IMPRATIO = 10.0             # friction-to-normal impedance ratio: stiff, non-creeping friction
CONTACT_SOLREF = (0.005, 1.0)        # time constant (s), damping ratio
CONTACT_SOLIMP = (0.6, 0.95, 0.001)  # impedance at zero and full width, width (m): model_check chose it
LEG_LATERAL_OFFSET = 0.1    # m: legs drawn either side of the sagittal plane (no planar effect)
SOLE_THICKNESS = 0.02       # m: box foot thickness above the sole plane
FOOT_WIDTH = 0.08           # m: box foot width (out of plane; no planar effect)
CONTACT_GROUP_ROBOT = 2     # contype bit of robot geoms: they meet the floor, not each other
CONTACT_GROUP_FLOOR = 1


def _inertial(body, mass: float, inertia: float, pos) -> None:
    body.add("inertial", pos=list(pos), mass=mass, diaginertia=[inertia, inertia, inertia])


def _robot_geom_defaults(root: mjcf.RootElement, robot: RobotParameters) -> None:
    root.default.geom.contype = CONTACT_GROUP_ROBOT
    root.default.geom.conaffinity = CONTACT_GROUP_FLOOR
    root.default.geom.condim = 3
    root.default.geom.friction = [robot.friction, 0.005, 0.0001]
    root.default.geom.solref = list(CONTACT_SOLREF)
    root.default.geom.solimp = list(CONTACT_SOLIMP)
    root.default.joint.type = "hinge"
    root.default.joint.axis = [0, -1, 0]
    root.default.joint.armature = 0
    root.default.joint.damping = 0


def _add_leg(trunk, robot: RobotParameters, leg: int, rgba) -> None:
    side = LEG_LATERAL_OFFSET if leg == 1 else -LEG_LATERAL_OFFSET
    thigh = trunk.add("body", name=f"thigh{leg}", pos=[0, side, 0])
    thigh.add("joint", name=f"hip{leg}")
    _inertial(thigh, robot.thigh_mass, robot.thigh_inertia, (0, 0, -robot.thigh_com_below_hip))
    thigh.add("geom", name=f"thigh{leg}_geom", type="capsule", size=[0.035],
              fromto=[0, 0, 0, 0, 0, -robot.thigh_length], rgba=rgba)

    shin = thigh.add("body", name=f"shin{leg}", pos=[0, 0, -robot.thigh_length])
    shin.add("joint", name=f"knee{leg}")
    _inertial(shin, robot.shin_mass, robot.shin_inertia, (0, 0, -robot.shin_com_below_knee))
    shin.add("geom", name=f"shin{leg}_geom", type="capsule", size=[0.03],
             fromto=[0, 0, 0, 0, 0, -robot.shin_length], rgba=rgba)

    foot = shin.add("body", name=f"foot{leg}", pos=[0, 0, -robot.shin_length])
    foot.add("joint", name=f"ankle{leg}")
    _inertial(foot, robot.foot_mass, robot.foot_inertia,
              (robot.foot_com_forward, 0, -robot.foot_com_below))
    sole_z = -robot.ankle_height
    centre_x = 0.5 * (robot.toe_ahead_of_ankle - robot.heel_behind_ankle)
    foot.add("geom", name=f"foot{leg}_sole", type="box",
             size=[0.5 * robot.sole_length, 0.5 * FOOT_WIDTH, 0.5 * SOLE_THICKNESS],
             pos=[centre_x, 0, sole_z + 0.5 * SOLE_THICKNESS], rgba=rgba)
    foot.add("site", name=f"heel{leg}", pos=[-robot.heel_behind_ankle, 0, sole_z], size=[0.008])
    foot.add("site", name=f"toe{leg}", pos=[robot.toe_ahead_of_ankle, 0, sole_z], size=[0.008])
    foot.add("site", name=f"sole{leg}", pos=[0, 0, sole_z], size=[0.008])


def build_model(robot: RobotParameters = DEFAULT_ROBOT) -> mjcf.RootElement:
    """The biped as a dm_control mjcf tree, from ``robot`` (Table I, Table IV, mu)."""
    root = mjcf.RootElement(model="biped_planar")
    root.compiler.angle = "radian"
    root.compiler.inertiafromgeom = "false"
    root.option.timestep = TIMESTEP
    root.option.gravity = [0, 0, -robot.gravity]
    root.option.integrator = "implicitfast"
    root.option.cone = "elliptic"
    root.option.impratio = IMPRATIO
    _robot_geom_defaults(root, robot)

    root.asset.add("texture", name="grid", type="2d", builtin="checker", width=256, height=256,
                   rgb1=[0.85, 0.85, 0.85], rgb2=[0.7, 0.7, 0.7])
    root.asset.add("material", name="grid", texture="grid", texrepeat=[8, 8], reflectance=0.1)
    root.worldbody.add("light", name="sun", pos=[0, -2, 3], dir=[0, 1, -1.5], directional=True)
    root.worldbody.add("geom", name="floor", type="plane", size=[50, 2, 0.1], material="grid",
                       contype=CONTACT_GROUP_FLOOR, conaffinity=CONTACT_GROUP_ROBOT)

    trunk = root.worldbody.add("body", name="trunk", pos=[0, 0, 0])
    trunk.add("joint", name="root_x", type="slide", axis=[1, 0, 0])
    trunk.add("joint", name="root_z", type="slide", axis=[0, 0, 1])
    trunk.add("joint", name="root_pitch", type="hinge", axis=[0, -1, 0])
    _inertial(trunk, robot.trunk_mass, robot.trunk_inertia, (0, 0, robot.trunk_com_above_hip))
    trunk.add("geom", name="trunk_geom", type="capsule", size=[0.06],
              fromto=[0, 0, 0.06, 0, 0, robot.trunk_length], rgba=[0.55, 0.6, 0.7, 1])
    trunk.add("geom", name="pelvis_geom", type="capsule", size=[0.04],
              fromto=[0, LEG_LATERAL_OFFSET, 0, 0, -LEG_LATERAL_OFFSET, 0], rgba=[0.55, 0.6, 0.7, 1])
    trunk.add("site", name="hip", pos=[0, 0, 0], size=[0.01])
    _add_leg(trunk, robot, 1, rgba=[0.85, 0.45, 0.3, 1])
    _add_leg(trunk, robot, 2, rgba=[0.3, 0.55, 0.85, 1])

    torque_limit = dict(zip(JOINT_NAMES, robot.limits.torque, strict=True))
    for name in JOINT_NAMES:
        limit = float(torque_limit[name])
        root.actuator.add("general", name=name, joint=name, gainprm=[1], biasprm=[0, 0, 0],
                          biastype="affine", forcelimited=True, forcerange=[-limit, limit])

    stand_height = robot.leg_reach + robot.ankle_height
    root.keyframe.add("key", name="stand", qpos=[0, stand_height] + [0] * 7)
    return root


def model_xml(robot: RobotParameters = DEFAULT_ROBOT) -> str:
    """The MJCF text of ``build_model(robot)``, as committed in models/biped_planar.xml."""
    header = ("<!-- Generated by design/model_builder.py from optimise/parameters.py "
              "(Table I, Table IV). Do not edit: run `make model`. -->\n")
    return header + build_model(robot).to_xml_string(precision=12, zero_threshold=1e-15)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Write models/biped_planar.xml from Table I.")
    parser.add_argument("--out", type=Path, default=MODEL_PATH, help="output path (default %(default)s)")
    parser.add_argument("--check", action="store_true",
                        help="exit 1 if the file differs from what would be written")
    args = parser.parse_args(argv)
    text = model_xml()
    if args.check:
        current = args.out.read_text() if args.out.exists() else ""
        if current != text:
            print(f"{args.out} is stale: run `make model`", file=sys.stderr)
            return 1
        print(f"{args.out} is up to date")
        return 0
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
