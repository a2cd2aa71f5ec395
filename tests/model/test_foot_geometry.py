"""The foot's footprint read from its URDF geometry."""

import numpy as np
import pytest

from gaitstop.model.example_robots import load_example_robot
from gaitstop.model.foot_geometry import FootGeometryWarning, sole_extent
from gaitstop.model.urdf_tree import parse_urdf

SAGITTAL = np.array([0.0, -1.0, 0.0])  # the chain's +x is then the URDF's +x


def _foot(collision: str, sole_z: float = 0.0) -> str:
    return f"""<robot name="foot">
      <link name="shank"><inertial><mass value="2"/><inertia ixx="0.1" iyy="0.1" izz="0.1"
        ixy="0" ixz="0" iyz="0"/></inertial></link>
      <link name="foot"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01"
        ixy="0" ixz="0" iyz="0"/></inertial>{collision}</link>
      <link name="sole"/>
      <joint name="ankle" type="revolute"><parent link="shank"/><child link="foot"/>
        <axis xyz="0 -1 0"/><limit effort="50" velocity="5" lower="-1" upper="1"/></joint>
      <joint name="sole_joint" type="fixed"><parent link="foot"/><child link="sole"/>
        <origin xyz="0 0 {sole_z}"/></joint>
    </robot>"""


def test_a_box_sole_reaches_its_own_ends():
    # a 0.2 m box, its centre 3 cm ahead of the sole frame: heel 0.07, toe 0.13
    box = (
        '<collision><origin xyz="0.03 0 0.01"/><geometry><box size="0.2 0.1 0.02"/></geometry>'
        "</collision>"
    )
    tree = parse_urdf(_foot(box), "foot")
    extent = sole_extent(tree, ["foot", "sole"], (), SAGITTAL, "sole")
    assert (extent.back, extent.front) == pytest.approx((0.07, 0.13))
    assert "collision box" in extent.source


def test_contact_spheres_touch_below_their_centres():
    spheres = "".join(
        f'<collision><origin xyz="{x} {y} -0.03"/><geometry><sphere radius="0.005"/></geometry>'
        "</collision>"
        for x in (-0.05, 0.12)
        for y in (-0.03, 0.03)
    )
    tree = parse_urdf(_foot(spheres, sole_z=-0.035), "foot")
    extent = sole_extent(tree, ["foot", "sole"], (), SAGITTAL, "sole")
    assert (extent.back, extent.front) == pytest.approx((0.05, 0.12))


def test_a_foot_without_geometry_has_no_footprint_and_a_missing_mesh_is_said():
    assert sole_extent(parse_urdf(_foot(""), "foot"), ["foot"], (), SAGITTAL, "sole") is None
    mesh = (
        '<collision><geometry><mesh filename="package://nowhere/foot.stl"/></geometry></collision>'
    )
    with pytest.warns(FootGeometryWarning, match="foot.stl"):
        assert sole_extent(parse_urdf(_foot(mesh), "foot"), ["foot"], (), SAGITTAL, "sole") is None


def test_g1_stands_on_its_four_contact_spheres():
    # g1_29dof_rev_1_0.urdf: spheres at x = -0.05 and 0.12 in left_ankle_roll_link, whose
    # pitch axis is +y, so the chain's +x is the URDF's -x: 0.12 behind, 0.05 ahead
    g1 = load_example_robot("g1")
    assert (g1.chain.sole.back, g1.chain.sole.front) == pytest.approx((0.12, 0.05), abs=1e-6)
    assert "footprint: 0.12 m behind" in load_example_robot("g1", contact="point").summary()


def test_a_y_up_collada_foot_is_turned_upright():
    # iCub's foot mesh is written Y_UP: its bounding box is 0.157 m along its file's z,
    # which is the sole's length only once turned upright (as written it stands on end)
    assert 0.14 < load_example_robot("icub").chain.sole.length < 0.17
