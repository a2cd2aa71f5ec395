"""What of the chain can strike the ground: the outline against Pinocchio's kinematics, and
the fall it ends a run with."""

from types import SimpleNamespace

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

import gaitstop
from gaitstop.errors import InfeasibleStateError
from gaitstop.model.ground_clearance import clearance_expressions, link_outline
from gaitstop.protocols import HELD
from gaitstop.recovery.stabilize import check_initial_state
from gaitstop.sim.simulate import _ContactWatch

INERTIAL = (
    '<inertial><origin xyz="0 0 {z}"/><mass value="{m}"/>'
    '<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>'
)
JOINT = (
    '<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
    '<origin xyz="0 0 {z}"/><axis xyz="0 -1 0"/>'
    '<limit lower="-3" upper="3" effort="50" velocity="10"/></joint>'
)
SHAPED = "".join(
    [
        '<robot name="shaped"><link name="foot"/>',
        JOINT.format(name="pivot", kind="continuous", parent="foot", child="shin", z=0),
        '<link name="shin">' + INERTIAL.format(z=0.25, m=2.0),
        '<visual><origin xyz="0 0 0.25"/><geometry><cylinder radius="0.05" length="0.5"/>'
        "</geometry></visual></link>",
        JOINT.format(name="knee", kind="revolute", parent="shin", child="thigh", z=0.5),
        '<link name="thigh">' + INERTIAL.format(z=0.25, m=2.0),
        '<visual><origin xyz="0.02 0 0.25" rpy="0.4 0.3 0"/><geometry>'
        '<cylinder radius="0.04" length="0.5"/></geometry></visual></link>',
        JOINT.format(name="hip", kind="revolute", parent="thigh", child="torso", z=0.5),
        '<link name="torso">' + INERTIAL.format(z=0.3, m=10.0),
        '<visual><origin xyz="0 0 0.3" rpy="0 0.2 0"/><geometry><box size="0.12 0.2 0.6"/>'
        "</geometry></visual>",
        '<visual><origin xyz="0.05 0 0.75"/><geometry><sphere radius="0.1"/></geometry>'
        "</visual></link></robot>",
    ]
)


@pytest.fixture(scope="module")
def shaped():
    return gaitstop.load_biped(SHAPED)


def _world_points(biped, q: np.ndarray, link: int, points: np.ndarray) -> np.ndarray:
    """Points of link ``link`` (3-D, in its frame) in the world, by Pinocchio."""
    data = biped.pin_model.createData()
    pin.forwardKinematics(biped.pin_model, data, q)
    placement = data.oMi[int(link) + 1]
    return points @ placement.rotation.T + placement.translation


def test_the_outline_is_the_joints_the_tip_and_the_shapes_above_link_zero(shaped):
    outline = link_outline(shaped.chain)
    names = list(outline.names)
    assert names[:3] == ["joint 'knee'", "joint 'hip'", "the chain's tip"]
    assert names.count("a cylinder of link 'thigh'") == 2  # both ends' rims
    assert names.count("a box of link 'torso'") == 8
    assert names.count("a sphere of link 'torso'") == 1
    assert not any("shin" in name for name in names)  # link 0 stands on the foot


def test_every_point_reaches_what_pinocchio_places_lowest(shaped):
    """Corners and the tip exactly; a sphere its centre less the radius; a cylinder's end the
    lowest of 2000 points on its rim, placed by Pinocchio's forward kinematics."""
    outline = link_outline(shaped.chain)
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = rng.uniform(-2.5, 2.5, shaped.n_links)
        heights = outline.heights(q)
        for k, (link, (a, b), radius, axis) in enumerate(
            zip(outline.links, outline.points, outline.radii, outline.axes)
        ):
            centre = np.array([a, 0.0, b])
            if np.any(axis):
                u = np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 1.0, 0.0])
                u /= np.linalg.norm(u)
                v = np.cross(axis, u)
                phi = np.linspace(0.0, 2.0 * np.pi, 2000, endpoint=False)[:, None]
                rim = centre + radius * (np.cos(phi) * u + np.sin(phi) * v)
                lowest = _world_points(shaped, q, link, rim)[:, 2].min()
                assert heights[k] == pytest.approx(lowest, abs=radius * 5e-6)
            else:
                world = _world_points(shaped, q, link, centre[None])[0, 2]
                assert heights[k] == pytest.approx(world - radius, abs=1e-12)


def test_a_run_falls_when_a_shape_is_below_the_ground_though_every_joint_is_above(shaped):
    """Bent at knee and hip, the torso's head strikes the floor while the joints and the tip
    (all a plan's clearance rows watch) stay above it."""
    q = np.array([np.pi / 2, 1.2, 1.5])
    outline = link_outline(shaped.chain)
    assert np.all(shaped.joint_heights(q) >= 0.0)
    assert outline.heights(q)[outline.names.index("the chain's tip")] > 0.0
    lowest, part = outline.lowest(q)
    assert lowest < 0.0 and part == "a sphere of link 'torso'"
    watch = _ContactWatch(shaped, pinned=True)
    events: list = []
    x = np.concatenate([q, np.zeros(3)])
    measurement = SimpleNamespace(contact=HELD, time=0.1, x=x, grf=np.zeros(2), slip=0.0)
    assert watch.update(measurement, events) == "ground strike"
    assert part in events[-1] and "below the ground (ground strike)" in events[-1]
    with pytest.raises(InfeasibleStateError, match=f"below the ground.*{part}"):
        check_initial_state(shaped, x, np.zeros(2))


def test_the_plans_clearance_rows_are_the_outline_bounded_below(shaped):
    """The rows a plan keeps: the outline's points at their exact heights, each cylinder's rim
    within 1 % of its radius below its exact reach (smoothed), per upright tip height."""
    outline = link_outline(shaped.chain)
    q = ca.SX.sym("q", shaped.n_links)
    rows = ca.Function("rows", [q], [clearance_expressions(shaped, q)])
    upright = outline.heights(shaped.equilibrium[:3])[outline.names.index("the chain's tip")]
    rng = np.random.default_rng(4)
    for _ in range(20):
        angles = rng.uniform(-2.5, 2.5, shaped.n_links)
        planned = np.array(rows(angles)).ravel() * upright
        exact = outline.heights(angles)
        cylinder = np.any(outline.axes != 0.0, axis=1)
        np.testing.assert_allclose(planned[~cylinder], exact[~cylinder], atol=1e-12)
        assert np.all(planned[cylinder] <= exact[cylinder] + 1e-12)
        assert np.all(planned[cylinder] >= exact[cylinder] - 0.01 * outline.radii[cylinder])
