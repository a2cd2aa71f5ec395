"""Every legged robot of example-robot-data loads with its catalogue call (issue 11)."""

import numpy as np
import pytest

from gaitstop.model.example_robots import EXAMPLE_ROBOTS, QUADRUPEDS, load_example_robot


@pytest.mark.parametrize("name", sorted(EXAMPLE_ROBOTS))
def test_example_robot_loads_as_a_planar_chain_with_its_whole_mass(name):
    import pinocchio as pin

    from gaitstop.model.example_robots import example_robot_urdf

    biped = load_example_robot(name)
    full = pin.buildModelFromUrdf(str(example_robot_urdf(name)))
    report = biped.reduction
    merged = [link for links in report.merged for link in links]
    bodies = {frame.name for frame in full.frames if frame.type == pin.FrameType.BODY}
    assert len(merged) == len(set(merged))
    ground = bodies - set(merged)  # a chain pinned at its root stands on that link
    assert ground == set() or (report.swing_foot is None and ground == {full.frames[1].name})
    whole = sum(inertia.mass for inertia in full.inertias)
    grounded = sum(full.inertias[0].mass for _ in ground)
    # a flat foot's mass rests on the ground, below the chain
    assert biped.total_mass + biped.foot.mass == pytest.approx(whole - grounded, rel=1e-9)
    assert biped.n_links >= 2
    com_height = biped.com(biped.equilibrium[: biped.n_links])
    assert abs(com_height[0]) < 1e-9 and com_height[1] > 0.0
    assert len(report.kept) == biped.n_inputs
    if name in QUADRUPEDS:
        assert all(reason for reason in report.locked.values())
        assert any(joint.startswith(("F", "LF", "RF", "lf", "rf")) for joint in report.locked)


def test_every_catalogued_robot_has_its_urdf_file():
    from gaitstop.model.example_robots import URDF_FILES, example_robot_urdf

    assert set(URDF_FILES) == set(EXAMPLE_ROBOTS)
    assert all(example_robot_urdf(name).is_file() for name in URDF_FILES)


def test_posture_out_of_the_plane_is_zeroed_and_reported():
    """Solo12's "standing" splays the legs by ±0.1 rad of HAA; the planar chain keeps the
    legs in the sagittal plane and says which posture values it set to zero."""
    solo = load_example_robot("solo12")
    assert solo.reduction.posture_zeroed == {"HL_HAA": 0.1, "HR_HAA": -0.1}
    assert solo.reduction.posture["HL_KFE"] == pytest.approx(1.6)
    assert "HL_HAA" not in solo.reduction.posture
    assert "posture values set to 0" in solo.summary()


def test_holding_torques_start_a_robot_whose_links_are_off_axis():
    solo = load_example_robot("solo12")
    np.testing.assert_array_equal(solo.default_initial_torque, solo.equilibrium_input)
    assert np.max(np.abs(solo.equilibrium_input)) > 1.0
