"""Scene XML assembly: the MJCF of one cell (table, channel, rope, gripper, cameras, lights).

The channel's walls come from its ChannelDef (walls.py), the rope from rope.py.

Colours as in the real cell, so perception segments the twin's images as it does the robot's:
green tablecloth, black channel, white gasket. The rope is a 1D flexcomp (MuJoCo 4 has no
cable plugin) laid out straight along x; its shape is set afterwards through the vertex
joints (see rope.py), so its rest shape stays straight.
"""

from __future__ import annotations

import math

from bt_gasket.backends.mujoco.cameras import CameraSpec
from bt_gasket.backends.mujoco.params import TwinParams
from bt_gasket.backends.mujoco.rope import ROPE_NAME, flexcomp_xml
from bt_gasket.backends.mujoco.walls import channel_mjcf
from bt_gasket.geometry.channels import ChannelDef, Pose2D

TABLE_RGBA = "0.16 0.50 0.20 1"
CHANNEL_RGBA = "0.03 0.03 0.03 1"
ROPE_RGBA = "0.96 0.96 0.94 1"
GRIPPER_RGBA = "0.55 0.57 0.60 1"
BACKDROP_RGBA = "0.75 0.08 0.08 1"
ROPE_START_Z = 0.05  # where the straight grid is compiled; rope.py moves the vertices


def _f(values: tuple[float, ...] | list[float]) -> str:
    return " ".join(f"{v:.6g}" for v in values)


def _yaw_quat(yaw: float) -> str:
    return _f((math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)))


def build_mjcf(channel: ChannelDef, pose: Pose2D, params: TwinParams,
               cameras: tuple[CameraSpec, ...], arm: str = "") -> str:
    """The whole scene as an MJCF string; `arm` is the arm's bodies (arm.py), last in the
    worldbody so every other body, joint and mocap keeps its index."""
    sol = params.solver
    fr = params.friction
    g = params.gripper
    contact = f'solref="{_f(sol.solref)}" solimp="{_f(sol.solimp)}"'
    max_w = max(c.width for c in cameras)
    max_h = max(c.height for c in cameras)

    wall_assets, walls = channel_mjcf(channel, pose, fr.channel, sol.wall_solimp,
                                      floor_solimp=sol.solimp)

    cams = []
    for c in cameras:
        x, y = c.xyaxes()
        cams.append(
            f'<camera name="{c.name}" pos="{_f(c.pos)}" xyaxes="{_f((*x, *y))}" '
            f'fovy="{c.fovy_deg}"/>'
        )

    px, py, pz = g.pad_half
    tip_h = g.tip_height
    tip_t = g.tip_half_thickness
    pad_z = tip_h + pz
    open_q = g.open_width / 2
    pad_range = f"0 {open_q + 0.012:.4f}"
    jaws = "\n".join(
        f"""      <body name="pad_{side}" gravcomp="1">
        <joint name="jaw_{side}" type="slide" axis="{sign} 0 0" range="{pad_range}" limited="true"
               damping="{g.jaw_damping}" armature="{g.jaw_armature}"
               solreflimit="{_f(sol.solref)}" solimplimit="{_f(sol.solimp)}"/>
        <geom name="pad_{side}" type="box" pos="{sign * px:.5f} 0 {pad_z:.5f}" size="{px} {py} {pz}"
              mass="0.02" condim="4" friction="{fr.pad} 0.005 0.0001" material="gripper"/>
        <geom name="tip_{side}" type="box" pos="{sign * tip_t:.5f} 0 {tip_h / 2:.5f}"
              size="{tip_t} {py} {tip_h / 2}" mass="0.002" friction="{fr.tip} 0.005 0.0001"
              material="gripper"/>
      </body>"""
        for side, sign in (("left", 1), ("right", -1))  # mirror images across the tool x axis
    )
    return f"""
<mujoco model="bt_gasket_cell">
  <compiler angle="radian"/>
  <option timestep="{sol.timestep}" integrator="discrete" solver="{sol.solver}"
          iterations="{sol.iterations}" cone="elliptic" impratio="{sol.impratio}"/>
  <visual>
    <quality shadowsize="0" offsamples="0"/>
    <global offwidth="{max(max_w, 640)}" offheight="{max(max_h, 480)}"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.25 0.25 0.25" specular="0 0 0"/>
    <map znear="0.01" zfar="5"/>
  </visual>
  <asset>
    <material name="table" rgba="{TABLE_RGBA}" specular="0" shininess="0"/>
    <material name="channel" rgba="{CHANNEL_RGBA}" specular="0" shininess="0"/>
    <material name="gripper" rgba="{GRIPPER_RGBA}" specular="0.1"/>
    {wall_assets}
  </asset>
  <default>
    <geom {contact} friction="0.5 0.005 0.0001"/>
    <default class="visual"><geom contype="0" conaffinity="0" group="2"/></default>
  </default>
  <worldbody>
    <light name="sun" directional="true" pos="0 0 2" dir="0.15 0.1 -1" diffuse="0.55 0.55 0.55"
           specular="0 0 0" castshadow="false"/>
    <geom name="table" type="plane" size="0.9 0.8 0.05" material="table"
          friction="{fr.table} 0.005 0.0001"/>
    <geom name="backdrop" class="visual" type="box" pos="0 -0.65 0.15" size="0.8 0.005 0.15"
          rgba="{BACKDROP_RGBA}"/>
    {walls}
    {chr(10).join("    " + c for c in cams)}
    <body name="hand_target" mocap="true" pos="0 -0.40 0.30"/>
    <body name="hand" pos="0 -0.40 0.30" gravcomp="1">
      <freejoint name="hand_free"/>
      <inertial pos="0 0 0.03" mass="{g.hand_mass}" diaginertia="0.002 0.002 0.002"/>
      <geom name="palm" class="visual" type="box" pos="0 0 {pad_z + pz + 0.012:.4f}"
            size="{open_q + 2 * px + 0.004:.4f} {py + 0.004:.4f} 0.010" material="gripper"/>
      <geom name="wrist" class="visual" type="cylinder" pos="0 0 {pad_z + pz + 0.06:.4f}"
            size="0.03 0.04" material="gripper"/>
      <site name="tcp" pos="0 0 0" size="0.002"/>
{jaws}
    </body>
    {flexcomp_xml(params, ROPE_START_Z, ROPE_RGBA)}
    {arm}
  </worldbody>
  <contact>
    <exclude body1="pad_left" body2="pad_right"/>
    <exclude body1="hand" body2="pad_left"/>
    <exclude body1="hand" body2="pad_right"/>
  </contact>
  <equality>
    <!-- A softer constraint than the contacts: two near-hard constraints in conflict (the
         weld driving the tool into a rigid rim) would read hundreds of newtons in a step. -->
    <weld name="hand_weld" body1="hand_target" body2="hand" solref="{_f(sol.solref)}"
          solimp="0.9 0.95 0.001 0.5 2"/>
    <connect name="attach" body1="hand" body2="{ROPE_NAME}_0" anchor="0 0 0" active="false"
             solref="0.004 1"/>
  </equality>
  <actuator>
    <position name="jaw_left" joint="jaw_left" kp="{g.pad_kp}" forcelimited="true"
              forcerange="-{g.pad_force} {g.pad_force}" ctrllimited="false"/>
    <position name="jaw_right" joint="jaw_right" kp="{g.pad_kp}" forcelimited="true"
              forcerange="-{g.pad_force} {g.pad_force}" ctrllimited="false"/>
  </actuator>
</mujoco>
"""
