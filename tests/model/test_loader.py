"""load_biped: built-in robots, re-rooting and leg merging, and every error case."""

import re
import warnings

import numpy as np
import pinocchio as pin
import pytest

import gaitstop
from gaitstop import errors
from gaitstop.model.catalogue import builtin_robot, example_robot_data_file
from helpers import random_states

DOUBLE_PENDULUM = (
    "cmeel.prefix/share/example-robot-data/robots/double_pendulum_description/urdf/"
    "double_pendulum_simple.urdf"
)


def _link(name, mass=1.0, inertia=0.1, z=0.2):
    return (
        f'<link name="{name}"><inertial><origin xyz="0 0 {z}"/><mass value="{mass}"/>'
        f'<inertia ixx="{inertia}" ixy="0" ixz="0" iyy="{inertia}" iyz="0" izz="{inertia}"/>'
        "</inertial></link>"
    )


def _joint(name, parent, child, z=0.0, axis="0 -1 0", kind="revolute", x=0.0):
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{x} 0 {z}"/><axis xyz="{axis}"/>'
        '<limit lower="-3" upper="3" effort="50" velocity="10"/></joint>'
    )


def _robot(*parts):
    return '<robot name="test">' + "".join(parts) + "</robot>"


def _chain(second_axis="0 -1 0", second_kind="revolute", mass=1.0, inertia=0.1):
    return _robot(
        '<link name="foot"/>',
        _joint("pivot", "foot", "a", kind="continuous"),
        _link("a"),
        _joint("j1", "a", "b", z=0.5, axis=second_axis, kind=second_kind),
        _link("b", mass=mass, inertia=inertia),
    )


def _biped(swing_knee_z=-0.4):
    """A torso with two two-link legs; the swing knee height is a parameter."""
    parts = [_link("torso", mass=10.0, z=0.3)]
    for side, knee_z in (("left", -0.4), ("right", swing_knee_z)):
        parts += [
            _joint(f"{side}_hip", "torso", f"{side}_thigh"),
            _link(f"{side}_thigh", z=-0.2),
            _joint(f"{side}_knee", f"{side}_thigh", f"{side}_shin", z=knee_z),
            _link(f"{side}_shin", z=-0.2),
            _joint(f"{side}_ankle", f"{side}_shin", f"{side}_foot", z=-0.4, kind="fixed"),
            f'<link name="{side}_foot"/>',
        ]
    return _robot(*parts)


def _configuration(model: pin.Model, angles: np.ndarray) -> np.ndarray:
    """Pinocchio configuration for joint angles (continuous joints take cos and sin)."""
    parts = []
    for joint, angle in zip(model.joints[1:], angles):
        parts.append([np.cos(angle), np.sin(angle)] if joint.nq == 2 else [angle])
    return np.concatenate(parts)


def test_builtin_models_have_the_expected_structure(models):
    assert {name: m.n_links for name, m in models.items()} == {
        "acrobot": 2,
        "rabbit": 3,
        "chain4": 4,
        "rabbit5": 3,
        "bolt": 3,
    }
    assert models["rabbit"].total_mass == pytest.approx(32.0)
    np.testing.assert_allclose(models["rabbit"].torque_limits, [200.0, 200.0])


def test_rabbit5_has_the_same_dynamics_as_rabbit(models):
    rabbit, rabbit5 = models["rabbit"], models["rabbit5"]
    for field in ("joint_positions", "masses", "coms", "inertias", "torque_limits"):
        np.testing.assert_allclose(
            getattr(rabbit5.chain, field), getattr(rabbit.chain, field), atol=1e-12
        )
    for x in random_states(rabbit, 5, seed=40):
        u = np.array([20.0, -30.0])
        np.testing.assert_allclose(rabbit5.dynamics(x, u), rabbit.dynamics(x, u), atol=1e-10)
        np.testing.assert_allclose(rabbit5.grf(x, u), rabbit.grf(x, u), atol=1e-10)


def test_bolt_is_a_three_link_chain_with_bolt_total_mass(models):
    bolt_urdf = builtin_robot("bolt").urdf
    full = pin.buildModelFromUrdf(str(bolt_urdf))
    full_mass = sum(inertia.mass for inertia in full.inertias)
    bolt = models["bolt"]
    assert bolt.n_links == 3
    assert bolt.total_mass == pytest.approx(full_mass, rel=1e-12)
    assert bolt.chain.joint_names == ("FL_KFE", "FL_HFE")


def test_chain_urdf_loads_as_it_is(models):
    """A foot-rooted chain keeps the URDF's joints: D(q) equals Pinocchio's own URDF model."""
    for name in ("acrobot", "rabbit", "chain4"):
        model = models[name]
        direct = pin.buildModelFromUrdf(str(builtin_robot(name).urdf))
        data = direct.createData()
        for x in random_states(model, 3, seed=41):
            q = x[: model.n_links]
            urdf_q = q.copy()
            urdf_q[0] -= model.chain.reference_angle
            expected = pin.crba(direct, data, _configuration(direct, urdf_q))
            expected = np.triu(expected) + np.triu(expected, 1).T
            np.testing.assert_allclose(model.mass_matrix(q), expected, atol=1e-12)


def test_double_pendulum_about_x_loads():
    path = example_robot_data_file(DOUBLE_PENDULUM)
    model = gaitstop.load_biped(path)
    direct = pin.buildModelFromUrdf(str(path))
    data = direct.createData()
    assert model.n_links == 2
    for x in random_states(model, 3, seed=42):
        q = x[:2]
        urdf_q = q - np.array([model.chain.reference_angle, 0.0])
        configuration = _configuration(direct, urdf_q)
        expected = pin.crba(direct, data, configuration)
        expected = np.triu(expected) + np.triu(expected, 1).T
        np.testing.assert_allclose(model.mass_matrix(q), expected, atol=1e-12)
        gravity = pin.computeGeneralizedGravity(direct, data, configuration)
        np.testing.assert_allclose(model.nonlinear_effects(q, np.zeros(2)), gravity, atol=1e-12)


def test_urdf_string_and_path_give_the_same_model(tmp_path):
    text = _chain()
    path = tmp_path / "chain.urdf"
    path.write_text(text)
    from_text, from_path = gaitstop.load_biped(text), gaitstop.load_biped(str(path))
    np.testing.assert_allclose(from_text.chain.masses, from_path.chain.masses)
    assert from_text.n_links == 2


def test_biped_tree_is_rerooted_and_merged():
    model = gaitstop.load_biped(_biped())
    assert model.n_links == 3
    assert model.total_mass == pytest.approx(14.0)
    np.testing.assert_allclose(model.chain.masses, [2.0, 2.0, 10.0])
    assert model.chain.joint_names == ("left_knee", "left_hip")
    swapped = gaitstop.load_biped(_biped(), foot_frame="right_foot")
    np.testing.assert_allclose(swapped.chain.coms, model.chain.coms, atol=1e-12)


@pytest.mark.parametrize(
    ("source", "options", "error", "names"),
    [
        (_chain(second_axis="0 -1 1"), {}, errors.JointAxisError, "j1"),
        (_chain(second_axis="0 -1 1"), {"locked_joints": []}, errors.JointAxisError, "j1"),
        (_chain(second_kind="prismatic"), {}, errors.UnsupportedJointError, "j1"),
        (_chain(mass=-1.0), {}, errors.InertiaError, "'b'"),
        (_chain(inertia=-0.1), {}, errors.InertiaError, "'b'"),
        (_chain(), {"foot_frame": "toe"}, errors.FootFrameError, "toe"),
        (_chain(), {"locked_joints": ["j1"]}, errors.ChainStructureError, "at least two links"),
        (_chain(), {"locked_joints": ["nope"]}, errors.ChainStructureError, "nope"),
        (_biped(swing_knee_z=-0.3), {}, errors.AsymmetricLegsError, "right_hip"),
        (
            _biped()
            .replace("right_foot", "rear_foot")
            .replace("left_foot", "front_foot")
            .replace(
                "</robot>",
                '<joint name="x" type="fixed"><parent link="torso"/>'
                '<child link="tail_foot"/></joint><link name="tail_foot"/></robot>',
            ),
            {},
            errors.FootFrameError,
            "more than two",
        ),
        (
            _robot('<link name="foot"/>', _joint("pivot", "foot", "a"), _link("a")),
            {},
            errors.ChainStructureError,
            "at least two links",
        ),
        (
            _robot(
                '<link name="a"/>',
                _link("b"),
                _link("c"),
                _joint("j", "a", "b"),
                _joint("k", "c", "b"),
            ),
            {},
            errors.ClosedLoopError,
            "'b'",
        ),
        (
            _robot(_link("a"), _link("b"), _joint("j", "a", "b"), _joint("k", "b", "a")),
            {},
            errors.ClosedLoopError,
            "root",
        ),
        ("<sdf version='1.6'/>", {}, errors.NotUrdfError, "<sdf>"),
        ("<robot><link", {}, errors.NotUrdfError, "XML"),
        ("no_such_robot", {}, errors.NotUrdfError, "neither a built-in"),
    ],
)
def test_errors_are_typed_and_name_the_culprit(source, options, error, names):
    with pytest.raises(error, match=names):
        gaitstop.load_biped(source, **options)


def test_every_error_is_a_gaitstop_error():
    with pytest.raises(errors.GaitstopError):
        gaitstop.load_biped("<robot/>")


def test_visuals_follow_the_chain_links(models):
    """Each URDF visual lands in its chain link's frame: RABBIT's tibia cylinder is centred
    half-way along link 0, the 5-link RABBIT's two tibias coincide in the plane, and Bolt
    keeps all nine meshes with resolvable files."""
    from gaitstop.model.mesh_files import resolve_mesh

    rabbit, rabbit5, bolt = models["rabbit"], models["rabbit5"], models["bolt"]
    tibia, pose = rabbit.chain.visuals[0][0]
    assert tibia.kind == "cylinder"
    np.testing.assert_allclose(pose[:3, 3], [0.2, 0.0, 0.0], atol=1e-12)
    for (_, left), (_, right) in [rabbit5.chain.visuals[0]]:
        np.testing.assert_allclose(left[[0, 2], 3], right[[0, 2], 3], atol=1e-12)
    meshes = [visual for link in bolt.chain.visuals for visual, _ in link]
    assert len(meshes) == 9
    assert all(
        resolve_mesh(visual.filename, bolt.chain.mesh_roots) is not None for visual in meshes
    )


def test_rabbit_by_name_and_by_path_are_the_same_robot():
    by_name = gaitstop.load_biped("rabbit")
    by_path = gaitstop.load_biped(builtin_robot("rabbit").urdf)
    assert by_path.friction_cone == by_name.friction_cone
    assert by_path.gravity == by_name.gravity == 9.8
    np.testing.assert_array_equal(by_path.equilibrium, by_name.equilibrium)
    np.testing.assert_array_equal(by_path.chain.masses, by_name.chain.masses)


def test_spec_legal_quirks_load():
    """An axis on a fixed joint, a massless link and a point mass (no rotational inertia)."""
    quirky = (
        _biped()
        .replace(
            '<joint name="left_ankle" type="fixed">',
            '<joint name="left_ankle" type="fixed"><axis xyz="1 0 0"/>',
        )
        .replace(
            "</robot>",
            '<joint name="imu" type="fixed"><parent link="torso"/><child link="imu_link"/>'
            '<origin xyz="0 0 0.1"/></joint><link name="imu_link"><inertial><mass value="0.5"/>'
            '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link></robot>',
        )
    )
    model = gaitstop.load_biped(quirky)
    assert model.total_mass == pytest.approx(14.5)
    assert "imu_link" in model.reduction.merged[-1]


def test_non_finite_origin_is_named():
    broken = _biped().replace('<origin xyz="0.0 0 -0.4"/>', '<origin xyz="0 nan -0.4"/>', 1)
    with pytest.raises(errors.NotUrdfError, match="left_knee.*non-finite"):
        gaitstop.load_biped(broken)


def test_keep_and_locked_joints():
    automatic = gaitstop.load_biped("bolt")
    kept = gaitstop.load_biped(
        builtin_robot("bolt").urdf, keep_joints=["FL_KFE", "FL_HFE", "FR_KFE", "FR_HFE"]
    )
    np.testing.assert_allclose(kept.chain.masses, automatic.chain.masses)
    assert kept.reduction.locked == {"FL_HAA": "not in keep_joints", "FR_HAA": "not in keep_joints"}
    with pytest.raises(errors.JointAxisError, match="not parallel"):
        gaitstop.load_biped("bolt", keep_joints=["FL_KFE", "FL_HAA"])
    knee_locked = gaitstop.load_biped(_biped(), locked_joints=["left_knee", "right_knee"])
    assert knee_locked.n_links == 2
    assert knee_locked.reduction.locked["left_knee"] == "given in locked_joints"


def _standing_leg(pivot_kind: str, axis: str = "0 -1 0") -> str:
    """A foot link, a pivot joint of the given kind, then shin, knee, thigh, hip and torso."""
    return _robot(
        '<link name="foot"/>',
        _joint("pivot", "foot", "shin", kind=pivot_kind, axis=axis),
        _link("shin"),
        _joint("knee", "shin", "thigh", z=0.5),
        _link("thigh"),
        _joint("hip", "thigh", "torso", z=0.5),
        _link("torso", mass=5.0),
    )


@pytest.mark.parametrize(
    "pivot_kind, axis, options",
    [
        ("fixed", "0 -1 0", {}),
        ("revolute", "0 -1 0", {"locked_joints": ["pivot"]}),
        ("prismatic", "0 0 1", {}),
    ],
)
def test_a_rigid_foot_joint_keeps_the_shin_pivoting_on_the_foot(pivot_kind, axis, options):
    """Fixed, locked or slid-and-locked, the foot joint makes foot and shin one body: the
    shin is still link 0, on the foot point (it was dropped, the knee becoming the pivot)."""
    pivoting = gaitstop.load_biped(_standing_leg("continuous"))
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "joint 'pivot' of the chain is prismatic: slides along")
        rigid = gaitstop.load_biped(_standing_leg(pivot_kind, axis), **options)
    assert rigid.chain.link_names == ("shin", "thigh", "torso")
    assert rigid.total_mass == pytest.approx(7.0)
    for name in ("joint_positions", "masses", "coms", "inertias"):
        np.testing.assert_allclose(getattr(rigid.chain, name), getattr(pivoting.chain, name))


def test_a_prismatic_joint_is_said_to_slide():
    with pytest.warns(gaitstop.ReductionWarning, match="'pivot' of the chain is prismatic: slides"):
        gaitstop.load_biped(_standing_leg("prismatic", "1 0 0"))


def test_a_leg_whose_axis_is_a_typo_is_named_with_its_axis():
    text = _biped()
    start = text.index('<joint name="right_knee"')
    typo = text[:start] + text[start:].replace('axis xyz="0 -1 0"', 'axis xyz="1 0 0"', 1)
    with pytest.raises(errors.ChainStructureError, match=r"axis typo.*right_hip"):
        gaitstop.load_biped(typo)
    with pytest.warns(gaitstop.ReductionWarning, match="j1.*perpendicular"):
        gaitstop.load_biped(
            _chain(second_axis="1 0 0").replace(
                "</robot>", _joint("j2", "b", "c", z=0.5) + _link("c") + "</robot>"
            )
        )


def test_up_axis_turns_a_y_up_description_upright():
    """The same biped under a root frame turned +90° about x: its up is the root's −y."""
    upright = gaitstop.load_biped(_biped())
    turned = _biped().replace(
        '<robot name="test">',
        '<robot name="test"><link name="base"/><joint name="mount" type="fixed">'
        '<parent link="base"/><child link="torso"/><origin rpy="1.5707963267948966 0 0"/>'
        "</joint>",
    )
    y_up = gaitstop.load_biped(turned, up_axis="-y")
    np.testing.assert_allclose(y_up.chain.masses, upright.chain.masses)
    np.testing.assert_allclose(
        y_up.chain.joint_positions, upright.chain.joint_positions, atol=1e-12
    )
    np.testing.assert_allclose(y_up.chain.coms, upright.chain.coms, atol=1e-12)
    with pytest.raises(errors.JointAxisError, match="not horizontal.*name it with up_axis"):
        gaitstop.load_biped(turned)
    with pytest.raises(errors.SettingError, match="up_axis"):
        gaitstop.load_biped(_biped(), up_axis="w")


def test_posture_poses_the_chain_and_bad_postures_are_named(tmp_path):
    bent = gaitstop.load_biped(_biped(), posture={"left_knee": 0.3, "right_knee": 0.3})
    straight = gaitstop.load_biped(_biped())
    hip = bent.chain.joint_positions[2]
    assert np.linalg.norm(hip) == pytest.approx(np.linalg.norm(straight.chain.joint_positions[2]))
    assert not np.allclose(bent.chain.coms, straight.chain.coms)
    assert bent.reduction.posture == {"left_knee": 0.3, "right_knee": 0.3}
    with pytest.raises(errors.ChainStructureError, match="unknown joint.*elbow"):
        gaitstop.load_biped(_biped(), posture={"elbow": 0.1})
    with pytest.raises(errors.SettingError, match="posture"):
        gaitstop.load_biped(_biped(), posture={"left_knee": float("nan")})
    with pytest.raises(errors.PostureError, match=r"'left_knee' stands upright at 3\.2 rad"):
        gaitstop.load_biped(_biped(), posture={"left_knee": 3.2, "right_knee": 3.2})
    above_zero = re.sub(
        r'(name="\w+_knee".*?)lower="-3" upper="3"', r'\1lower="0.1" upper="2"', _biped()
    )
    with pytest.raises(errors.PostureError, match=r"\[0\.1, 2\] rad") as caught:
        gaitstop.load_biped(above_zero)
    assert caught.value.posture == 0.0 and (caught.value.lower, caught.value.upper) == (0.1, 2.0)
    assert gaitstop.load_biped(above_zero, posture={"left_knee": 0.3, "right_knee": 0.3})
    urdf = tmp_path / "robot.urdf"
    urdf.write_text(_biped())
    (tmp_path / "robot.srdf").write_text(
        '<robot name="test"><group_state name="crouch" group="all">'
        '<joint name="left_knee" value="0.3"/><joint name="right_knee" value="0.3"/>'
        "</group_state></robot>"
    )
    from_srdf = gaitstop.load_biped(urdf, posture="crouch")
    np.testing.assert_allclose(from_srdf.chain.coms, bent.chain.coms)
    with pytest.raises(errors.SettingError, match=r"robot.srdf \['crouch'\]"):
        gaitstop.load_biped(urdf, posture="half_sitting")


def test_joint_limits_are_kept_and_checked_on_the_initial_state():
    model = gaitstop.load_biped(_biped())
    np.testing.assert_allclose(model.position_limits, [[-3.0, 3.0], [-3.0, 3.0]])
    np.testing.assert_allclose(model.velocity_limits, [10.0, 10.0])
    x0 = model.equilibrium.copy()
    x0[1] = 3.2
    with pytest.raises(errors.InfeasibleStateError, match="left_knee.*outside its limits"):
        gaitstop.stabilize(model, x0, duration=0.01)
    x0 = model.equilibrium.copy()
    x0[model.n_links + 2] = 11.0
    with pytest.raises(errors.InfeasibleStateError, match="left_hip.*velocity limit"):
        gaitstop.stabilize(model, x0, duration=0.01)


XACRO_CHAIN = """<?xml version="1.0"?>
<robot name="xchain" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:arg name="torso_mass" default="10"/>
  <xacro:property name="leg_length" value="$(arg leg_length)"/>
  <xacro:macro name="body" params="name mass z">
    <link name="${name}"><inertial><mass value="${mass}"/><origin xyz="0 0 ${z}"/>
      <inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  </xacro:macro>
  <xacro:body name="foot" mass="1" z="0"/>
  <xacro:body name="leg" mass="5" z="${leg_length / 2}"/>
  <xacro:body name="torso" mass="$(arg torso_mass)" z="0.3"/>
  <joint name="pivot" type="continuous"><parent link="foot"/><child link="leg"/>
    <axis xyz="0 1 0"/></joint>
  <joint name="hip" type="revolute"><parent link="leg"/><child link="torso"/>
    <origin xyz="0 0 ${leg_length}"/><axis xyz="0 1 0"/>
    <limit effort="100" lower="-3" upper="3" velocity="10"/></joint>
</robot>
"""


def test_a_xacro_with_arguments_expands_to_the_robot_its_urdf_describes(tmp_path):
    expanded = gaitstop.load_biped(XACRO_CHAIN, xacro_args={"leg_length": 0.8, "torso_mass": "12"})
    assert expanded.total_mass == pytest.approx(17.0)  # leg 5 + torso 12 (the foot is ground)
    np.testing.assert_allclose(expanded.chain.joint_positions[1], [0.8, 0.0], atol=1e-12)
    # the built-in acrobot is robots/chain.urdf.xacro with robot:=acrobot
    source = builtin_robot("acrobot").urdf.parents[1] / "robots" / "chain.urdf.xacro"
    from_xacro = gaitstop.load_biped(source, xacro_args={"robot": "acrobot"})
    built_in = gaitstop.load_biped("acrobot")
    np.testing.assert_allclose(from_xacro.equilibrium, built_in.equilibrium)
    x = built_in.equilibrium + 0.1
    u = np.ones(built_in.n_inputs)
    np.testing.assert_allclose(from_xacro.dynamics(x, u), built_in.dynamics(x, u), atol=1e-12)
    assert from_xacro.friction_cone == built_in.friction_cone


def test_a_xacro_that_does_not_expand_is_a_typed_error_naming_the_argument_or_macro():
    with pytest.raises(errors.XacroError, match="leg_length"):
        gaitstop.load_biped(XACRO_CHAIN)
    with pytest.raises(errors.XacroError, match="xacro:nomacro"):
        gaitstop.load_biped(
            XACRO_CHAIN.replace("</robot>", "<xacro:nomacro/></robot>"),
            xacro_args={"leg_length": "1"},
        )
    with pytest.raises(errors.SettingError, match="xacro_args"):
        gaitstop.load_biped("rabbit", xacro_args={"leg_length": "1"})
    with pytest.raises(errors.SettingError, match="xacro_args"):
        gaitstop.load_biped(XACRO_CHAIN, xacro_args={"leg_length": None})


def _biped_with_waist():
    """The test biped with its torso split at a waist pitch joint: pelvis below, chest above."""
    text = _biped().replace(_link("torso", mass=10.0, z=0.3), _link("torso", mass=4.0, z=0.1))
    chest = _joint("waist", "torso", "chest", z=0.2) + _link("chest", mass=6.0, z=0.25)
    return text.replace("</robot>", chest + "</robot>")


def test_a_waist_joint_kept_is_a_chain_link_above_the_merged_legs():
    legs = ["left_knee", "left_hip", "right_hip", "right_knee"]
    with_waist = gaitstop.load_biped(_biped_with_waist(), keep_joints=[*legs, "waist"])
    locked = gaitstop.load_biped(_biped_with_waist(), keep_joints=legs)
    assert with_waist.n_links == 4 and locked.n_links == 3
    assert with_waist.chain.joint_names == ("left_knee", "left_hip", "waist")
    assert with_waist.total_mass == pytest.approx(locked.total_mass)
    # the same motion with the waist still: the same kinetic and potential energy
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = locked.equilibrium[:3] + rng.uniform(-0.5, 0.5, 3)
        v = rng.uniform(-2.0, 2.0, 3)
        x4 = np.r_[q, 0.0, v, 0.0]
        assert with_waist.energy(x4) == pytest.approx(locked.energy(np.r_[q, v]), rel=1e-10)
    arm = _joint("shoulder", "torso", "arm", z=0.3) + _link("arm", mass=1.0, z=-0.2)
    with_arm = _biped_with_waist().replace("</robot>", arm + "</robot>")
    assert gaitstop.load_biped(with_arm, keep_joints=[*legs, "waist"]).n_links == 4
    with pytest.raises(errors.ChainStructureError, match="chain up from the hips"):
        gaitstop.load_biped(with_arm, keep_joints=[*legs, "waist", "shoulder"])  # a branch
