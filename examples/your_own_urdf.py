"""Load a biped from URDF text of your own, see how gaitstop reduced it, and push it.

The robot is written here as a string: a torso on two legs (thigh and shin,
point feet), revolute joints about −y. gaitstop finds the feet (links named
``*foot*``), merges the legs (double support, legs together), and stands the
chain on its foot. Then it is pushed from upright with growing pushes (the
centre of mass's horizontal speed, per metre of its height) to find how hard
a push the default controller recovers from on this robot.
Usage: python examples/your_own_urdf.py [--duration 4] [--pushes 0.01,0.02,0.05,0.1]
"""

import argparse

import gaitstop
from gaitstop.sweep.states import standard_push


def link(name: str, mass: float, length: float, radius: float) -> str:
    """A cylinder link hanging down from its joint (−z), centre of mass halfway."""
    inertia = mass * length**2 / 12.0
    return f"""
  <link name="{name}">
    <inertial><origin xyz="0 0 {-length / 2}"/><mass value="{mass}"/>
      <inertia ixx="{inertia}" ixy="0" ixz="0" iyy="{inertia}" iyz="0" izz="{inertia}"/>
    </inertial>
    <visual><origin xyz="0 0 {-length / 2}"/>
      <geometry><cylinder length="{length}" radius="{radius}"/></geometry></visual>
  </link>"""


def joint(name: str, parent: str, child: str, offset: float, effort: float = 150.0) -> str:
    return f"""
  <joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>
    <origin xyz="0 0 {offset}"/><axis xyz="0 -1 0"/>
    <limit effort="{effort}" lower="-2.5" upper="2.5" velocity="20"/></joint>"""


def my_biped() -> str:
    """URDF text: torso (rooted at the hip) with two identical legs."""
    parts = [
        '<robot name="my_biped">',
        """
  <link name="torso">
    <inertial><origin xyz="0 0 0.25"/><mass value="15"/>
      <inertia ixx="0.4" ixy="0" ixz="0" iyy="0.4" iyz="0" izz="0.4"/></inertial>
    <visual><origin xyz="0 0 0.25"/>
      <geometry><box size="0.15 0.25 0.5"/></geometry></visual>
  </link>""",
    ]
    for side in ("left", "right"):
        parts += [
            joint(f"{side}_hip", "torso", f"{side}_thigh", 0.0),
            link(f"{side}_thigh", 5.0, 0.45, 0.04),
            joint(f"{side}_knee", f"{side}_thigh", f"{side}_shin", -0.45),
            link(f"{side}_shin", 3.0, 0.45, 0.03),
            f"""
  <joint name="{side}_ankle" type="fixed"><parent link="{side}_shin"/>
    <child link="{side}_foot"/><origin xyz="0 0 -0.45"/></joint>
  <link name="{side}_foot"/>""",
        ]
    parts += ['  <gaitstop friction_coefficient="0.5" gravity="9.81"/>', "</robot>"]
    return "\n".join(parts)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=4.0, help="simulated seconds")
    parser.add_argument("--pushes", default="0.01,0.02,0.05,0.1", help="push sizes, 1/s")
    arguments = parser.parse_args()

    biped = gaitstop.load_biped(my_biped())
    print(biped.summary())  # links, masses, limits, and which joints were kept or locked
    print("push (1/s)  outcome          ends at (s)  min cone margin (N)")
    for push in (float(text) for text in arguments.pushes.split(",")):
        x0 = standard_push(biped, push)  # the centre of mass moving at push × its height
        result = gaitstop.stabilize(biped, x0, duration=arguments.duration)
        cause = f" ({result.fall_cause})" if result.fall_cause else ""
        print(
            f"{push:10.3f}  {result.outcome + cause:<16} {result.t[-1]:11.3f}"
            f"  {result.cone_margin.min():19.1f}"
        )


if __name__ == "__main__":
    main()
