"""A MuJoCo plant: the standing chain on a sphere foot with Coulomb friction.

An independent check of the pinned-foot plant: the same
:class:`~gaitstop.model.planar_chain.PlanarChain` is written to MJCF in code
(no URDF or YAML) as a free planar chain — slides along x and z, a hinge about
−y at the foot for link 0 and hinges about −y at ``chain.joint_positions`` for
joints 1..n−1 — whose foot is a small sphere centred on the pivot, resting on
a plane with friction μ. Nothing holds the foot: it slips when the friction
cone cannot supply the tangential force, and lifts when the normal force would
pull. Contact is MuJoCo's soft contact made as hard as the 0.1 ms step allows:
elliptic cone, ``impratio`` 10, 30 no-slip iterations, ``solref`` 0.001 1,
``solimp`` 0.99 0.999 0.0005. Links do not collide with each other; only the
foot touches the ground.

The actuators are MuJoCo's ``filterexact`` dynamics (exact per-step update of
τ̇ = a(u − τ), eq. 117) or plain motors when the bandwidth is infinite.

Measured with mujoco 4.0.1 (``tests/test_mujoco_plant.py``, scratch runs):

- MuJoCo's mass matrix and bias forces, restricted to the standing
  coordinates, equal the standing model's D(q) and H(q, q̇) + G(q) to 6e-14
  (rabbit, acrobot, chain4; seeded random states at 2 rad/s; Bolt 2e-15).
- At the same state and torques the GRF differs from the pinned plant's by
  0.4 N (thesis state). Under K_B from the thesis state, over 0.5 s, the
  trajectory stays within 0.067 rad and 0.27 rad/s of the pinned plant's, the
  GRF within (4.0, 12.8) N, and the foot holds (slip 1e-7 m, the soft
  contact's creep). The gap is the rolling of the sphere: its centre moves
  by −r Δq0, which feeds the torques into the unactuated channel (a moment
  of about m r c_z q̈0 about the pivot). It is linear in the radius (0.5 mm:
  0.0064 rad, 0.027 rad/s, (0.39, 1.1) N) down to a floor of 2e-4 rad,
  2.5e-3 rad/s, 0.08 N at r = 4 µm (soft contact and the 0.1 ms
  semi-implicit Euler step; RK4 is no closer).
- The settled penetration is 1.2e-7 m under RABBIT's weight (7.5e-8 m
  acrobot, 5.7e-7 m Bolt). :meth:`~MujocoPlant.reset` sinks the sphere to
  it: F_N equals the weight to 4e-8 N over 0.1 s at x*, where a sphere
  started barely touching carries 309.9 of 313.6 N and rings by 4 N.
- A sliding foot is pushed off the ground by MuJoCo's convex contact model
  (see :data:`LIFT_CLEARANCE`), so while it slides F_N chatters from one
  0.1 ms step to the next, between zero and above the demanded force.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

from gaitstop.model.actuator import ActuatorModel, default_actuators
from gaitstop.model.standing_model import StandingModel
from gaitstop.protocols import (
    FOOT_ROLL,
    HELD,
    LIFT_OFF,
    OVERLOAD,
    SLIP,
    TIME_RESOLUTION,
    PlantMeasurement,
)
from gaitstop.sim.mjcf import (
    CONTACT_SOLREF,
    LIFT_CLEARANCE,
    contact_settings,
    import_mujoco,
    mjcf_numbers,
    mjcf_plane_point,
    mjcf_root,
)

SLIP_SPEED = 1e-3
"""m/s: tangential speed of the foot's contact point above which it slides.

A holding contact creeps at up to 1e-6 m/s under the soft contact (measured
under K_B from the thesis and mild states); a foot that slides because the
cone is too small moves at 1e-2 to 0.4 m/s.
"""
SLIDE_X, SLIDE_Z = 0, 1
"""Indices of the foot's horizontal and vertical slides in qpos and qvel."""
HINGES = slice(2, None)
"""qpos and qvel entries of the standing coordinates q0..q_{n−1} (a point foot)."""
FOOT_PITCH = 2
"""qpos and qvel entry of a flat foot's own turn (its chain's hinges follow it)."""
ROLL_ANGLE = 1e-3
"""rad a flat foot may turn from level before it has rolled onto its heel or toe (the soft
contact's own tilt under a load shifted to one edge is below 1e-5 rad)."""
FOOT_RADIUS = 0.005
"""m: the point foot's sphere at most (the outside measurement's RABBIT foot)."""
FOOT_RADIUS_PER_HEIGHT = 0.01
"""The point foot's sphere at most this fraction of the centre of mass height at x*."""
FOOT_THICKNESS = 0.01
"""m: the flat foot's box, heel to toe long, this thick (its top is not touched)."""
FOOT_WIDTH = 0.1
"""m: the box's width (a planar chain: only its length matters)."""


def point_foot_radius(biped: StandingModel) -> float:
    """The sphere a point foot stands on: 5 mm, or 1% of the CoM height ℓ at x* if smaller, m.

    The sphere's roll is the plant's one departure from a point foot: the moment
    about m r ℓ q̈0 beside the inertial m ℓ² q̈0 (module notes), a fraction r/ℓ.
    A sphere in proportion to the robot keeps that fraction at most 1% for
    every robot: RABBIT (ℓ = 0.70 m), the acrobot and chain4 keep 5 mm; Bolt's
    and Solo's ~0.28 m take ~2.8 mm, example-robot-data's double pendulum
    (ℓ = 0.13 m) 1.3 mm, where 5 mm (4% of ℓ) rolled it out of its recovery.
    """
    return min(FOOT_RADIUS, FOOT_RADIUS_PER_HEIGHT * biped.com_height)


def chain_mjcf(
    biped: StandingModel,
    actuators: ActuatorModel,
    friction_coefficient: float,
    foot_radius: float,
    physics_step: float,
) -> str:
    """MJCF text of the standing chain on a sphere foot (or a flat box foot) on the ground.

    Parameters
    ----------
    biped : StandingModel
        Its ``chain`` gives the links' masses, centres of mass, inertias about
        the sagittal axis and joint positions; its ``gravity`` the gravity.
    actuators : ActuatorModel
        ``filterexact`` actuators with time constant 1/a, or plain motors when ideal.
    friction_coefficient : float
        Coulomb μ of the foot on the ground.
    foot_radius : float
        Radius of the foot sphere, m; its centre is the pivot.
    physics_step : float
        MuJoCo's time step, s.

    Returns
    -------
    str
        The model; qpos is (foot x, foot z, q0, …, q_{n−1}); on a flat foot
        (foot x, foot z, foot pitch, ankle, q1, …), the ankle's hinge turning
        link 0 from the foot, and every joint's actuator, the ankle's first.
    """
    chain = biped.chain
    root, contact = mjcf_root(
        chain.name, physics_step, biped.gravity, friction_coefficient, CONTACT_SOLREF
    )
    world = ET.SubElement(root, "worldbody")
    ET.SubElement(world, "geom", name="ground", type="plane", size="0 0 1", **contact)
    parent = _flat_foot_body(world, biped, contact) if biped.is_flat_footed else world
    for index in range(chain.n_links):
        position = chain.joint_positions[index] if index else np.zeros(2)
        if index == 0 and biped.is_flat_footed:
            position = np.array([0.0, biped.foot.ankle_height])
        body = ET.SubElement(parent, "body", name=f"link{index}", pos=mjcf_plane_point(position))
        if index == 0 and not biped.is_flat_footed:
            ET.SubElement(body, "joint", name="foot_x", type="slide", axis="1 0 0")
            ET.SubElement(body, "joint", name="foot_z", type="slide", axis="0 0 1")
        ET.SubElement(body, "joint", name=f"q{index}", type="hinge", axis="0 -1 0")
        inertia = float(chain.inertias[index])
        ET.SubElement(
            body,
            "inertial",
            pos=mjcf_plane_point(chain.coms[index]),
            mass=repr(float(chain.masses[index])),
            diaginertia=mjcf_numbers(inertia, inertia, inertia),
        )
        if index == 0 and not biped.is_flat_footed:
            ET.SubElement(
                body, "geom", name="foot", type="sphere", size=repr(float(foot_radius)), **contact
            )
        parent = body
    actuator = ET.SubElement(root, "actuator")
    dynamics = (
        {}
        if actuators.ideal
        else {"dyntype": "filterexact", "dynprm": repr(1.0 / float(actuators.bandwidth))}
    )
    for index in range(biped.actuated.start, chain.n_links):
        ET.SubElement(actuator, "general", name=f"u{index}", joint=f"q{index}", **dynamics)
    return ET.tostring(root, encoding="unicode")


def _flat_foot_body(world: ET.Element, biped: StandingModel, contact: dict) -> ET.Element:
    """The flat foot: a box from heel to toe on slides and its own hinge, the ankle above.

    Its origin is the ankle's foot print on the ground; the box's bottom lies
    on it; it carries the foot's mass at its centre of mass (half the ankle's
    height up, which a foot at rest does not feel).
    """
    foot = biped.foot
    body = ET.SubElement(world, "body", name="sole", pos="0 0 0")
    ET.SubElement(body, "joint", name="foot_x", type="slide", axis="1 0 0")
    ET.SubElement(body, "joint", name="foot_z", type="slide", axis="0 0 1")
    ET.SubElement(body, "joint", name="foot_pitch", type="hinge", axis="0 -1 0")
    mass = max(foot.mass, 1e-3)
    inertia = mass * (foot.length**2 + FOOT_THICKNESS**2) / 12.0
    ET.SubElement(
        body,
        "inertial",
        pos=mjcf_plane_point((foot.com_forward, 0.5 * foot.ankle_height)),
        mass=repr(mass),
        diaginertia=mjcf_numbers(inertia, inertia, inertia),
    )
    ET.SubElement(
        body,
        "geom",
        name="foot",
        type="box",
        pos=mjcf_plane_point((0.5 * (foot.toe - foot.heel), 0.5 * FOOT_THICKNESS)),
        size=mjcf_numbers(0.5 * foot.length, 0.5 * FOOT_WIDTH, 0.5 * FOOT_THICKNESS),
        **contact,
    )
    return body


class MujocoPlant:
    """The standing robot simulated by MuJoCo on a sphere foot that can slip or lift.

    Parameters
    ----------
    biped : StandingModel
        The simulated robot; its friction cone's ``f_max`` decides overload.
    actuators : ActuatorModel, optional
        Default: bandwidth 30 rad/s (eq. 117) and the biped's torque limits.
    friction_coefficient : float, optional
        μ of the foot on the ground; default the biped's cone's μ.
    foot_radius : float, optional
        Radius of a point foot's sphere, m; default :func:`point_foot_radius`.
    physics_step : float
        MuJoCo's time step, s; a divisor of
        :data:`~gaitstop.sim.plant.TIME_RESOLUTION`.
    slip_speed : float
        Tangential speed of the contact point (m/s) above which the foot slides.

    Attributes
    ----------
    biped : StandingModel
    actuators : ActuatorModel
    pinned : bool
        False: the foot is free to slip or lift (read by :func:`gaitstop.simulate`).
    model, data
        MuJoCo's ``MjModel`` and ``MjData`` of the run.

    Raises
    ------
    OptionalDependencyError
        mujoco is not installed.
    SettingError
        ``physics_step`` does not divide 0.1 ms, or the radius or μ is not positive.
    """

    pinned = False

    def __init__(
        self,
        biped: StandingModel,
        actuators: ActuatorModel | None = None,
        *,
        friction_coefficient: float | None = None,
        foot_radius: float | None = None,
        physics_step: float = TIME_RESOLUTION,
        slip_speed: float = SLIP_SPEED,
    ):
        mujoco = import_mujoco()
        if foot_radius is None:
            foot_radius = point_foot_radius(biped)
        mu = contact_settings(biped.friction_cone, friction_coefficient, foot_radius, physics_step)
        self.biped = biped
        self.actuators = actuators or default_actuators(biped)
        self.friction_coefficient = float(mu)
        self.foot_radius = float(foot_radius)
        self.physics_step = float(physics_step)
        self.slip_speed = float(slip_speed)
        self.mjcf = chain_mjcf(
            biped, self.actuators, self.friction_coefficient, self.foot_radius, self.physics_step
        )
        self._mujoco = mujoco
        self.model = mujoco.MjModel.from_xml_string(self.mjcf)
        self.data = mujoco.MjData(self.model)
        self._query = mujoco.MjData(self.model)
        self._foot_geom = self.model.geom("foot").id
        self._foot_body = int(self.model.geom_bodyid[self._foot_geom])
        self.flat = biped.is_flat_footed
        self._hinges = slice(FOOT_PITCH + 1, None) if self.flat else HINGES
        self._touching = 0.0 if self.flat else self.foot_radius
        self._point_jacobian = np.zeros((3, self.model.nv))
        self._steps = 0
        self._start: tuple[float, float] | None = None

    def reset(self, x0: np.ndarray, torque0: np.ndarray) -> PlantMeasurement:
        """Start at x0 with actual torques torque0, the foot on the ground at the origin.

        The sphere's contact point starts at rest (its centre moves at −r q̇0,
        rolling), sunk to the penetration at which the soft contact carries the
        demanded normal force with no vertical acceleration of the centre.

        Raises
        ------
        StateError
            x0 or torque0 has the wrong shape or non-finite entries.
        """
        mujoco, data = self._mujoco, self.data
        x0 = self.biped.check_state(x0, "x0")
        torque0 = self.biped.check_input(torque0, "torque0")
        n = self.biped.n_links
        mujoco.mj_resetData(self.model, data)
        data.qpos[self._hinges] = x0[:n]
        data.qvel[self._hinges] = x0[n:]
        if not self.flat:  # the sphere rolls
            data.qvel[SLIDE_X] = -self.foot_radius * x0[n]
        data.ctrl[:] = torque0
        if not self.actuators.ideal:
            data.act[:] = torque0
        data.qpos[SLIDE_Z] = self._resting_height()
        mujoco.mj_forward(self.model, data)
        self._steps = 0
        self._start = (float(data.qpos[SLIDE_X]), float(data.qpos[self._hinges][0]))
        return self._measure()

    def _vertical_acceleration(self, height: float) -> float:
        self.data.qpos[SLIDE_Z] = height
        self._mujoco.mj_forward(self.model, self.data)
        return float(self.data.qacc[SLIDE_Z])

    def _resting_height(self) -> float:
        """Foot height (m) at which the sphere's centre has no vertical acceleration.

        Secant iterations on the penetration, which the soft contact makes
        nearly linear in the normal force; the sphere just touches (height r)
        when the state would lift the foot whatever the penetration.
        """
        touching = self._touching
        low, high = touching - 1e-6, touching - 1e-8
        acceleration_low = self._vertical_acceleration(low)
        acceleration_high = self._vertical_acceleration(high)
        for _ in range(8):
            if acceleration_high == acceleration_low or abs(acceleration_high) < 1e-12:
                break
            slope = (acceleration_high - acceleration_low) / (high - low)
            low, acceleration_low = high, acceleration_high
            high = min(high - acceleration_high / slope, touching)
            acceleration_high = self._vertical_acceleration(high)
        return high

    def step(self, command: np.ndarray, duration: float) -> PlantMeasurement:
        """Hold the saturated ``command`` for ``duration`` s and report the state reached.

        Raises
        ------
        ValueError
            ``duration`` is not a positive multiple of the physics step.
        RuntimeError
            Called before :meth:`reset`.
        """
        if self._start is None:
            raise RuntimeError("MujocoPlant.step() before reset()")
        steps = duration / self.physics_step
        if not (steps > 0.5 and abs(steps - round(steps)) < 1e-6):
            raise ValueError(
                f"duration {duration} s is not a positive multiple of the physics step "
                f"{self.physics_step} s"
            )
        command = self.actuators.saturate(self.biped.check_input(command, "command"))
        self.data.ctrl[:] = command
        self._mujoco.mj_step(self.model, self.data, int(round(steps)))
        self._mujoco.mj_forward(self.model, self.data)
        self._steps += int(round(steps))
        return self._measure()

    def _foot_contacts(self) -> list[int]:
        """Indices of the active contacts that involve the foot."""
        data = self.data
        return [
            index
            for index in range(data.ncon)
            if data.contact[index].efc_address >= 0
            and self._foot_geom in (data.contact[index].geom1, data.contact[index].geom2)
        ]

    def _ground_force(self, index: int) -> np.ndarray:
        """World force (3,) the ground exerts on the foot through contact ``index``, N."""
        contact = self.data.contact[index]
        wrench = np.zeros(6)
        self._mujoco.mj_contactForce(self.model, self.data, index, wrench)
        force = contact.frame.reshape(3, 3).T @ wrench[:3]
        return force if contact.geom2 == self._foot_geom else -force

    def _sliding_speed(self) -> float:
        """Horizontal speed (m/s) of the foot's material point touching the ground.

        The sphere touches the plane directly below its centre; a flat foot's
        sole is taken at its middle.
        """
        data = self.data
        below = FOOT_THICKNESS / 2.0 if self.flat else self.foot_radius
        lowest = data.geom_xpos[self._foot_geom] - np.array([0.0, 0.0, below])
        self._mujoco.mj_jac(self.model, data, self._point_jacobian, None, lowest, self._foot_body)
        return float(abs(self._point_jacobian[0] @ data.qvel))

    def _measure(self) -> PlantMeasurement:
        """The standing state, the GRF on the chain and the contact state.

        On a flat foot the chain's q0 is the foot's pitch plus the ankle's
        angle, and its GRF the ground's force less the foot's weight (the
        force at the ankle while the foot stays put); the foot has rolled when
        it turns more than :data:`ROLL_ANGLE` from level.
        """
        data = self.data
        x = np.concatenate([data.qpos[self._hinges], data.qvel[self._hinges]])
        torque = data.ctrl.copy() if self.actuators.ideal else data.act.copy()
        contacts = self._foot_contacts()
        force = sum((self._ground_force(index) for index in contacts), np.zeros(3))
        grf = force[[0, 2]]
        if self.flat:
            n = self.biped.n_links
            x[0] += data.qpos[FOOT_PITCH]
            x[n] += data.qvel[FOOT_PITCH]
            grf = grf - np.array([0.0, self.biped.foot.mass * self.biped.gravity])
        if not contacts and data.qpos[SLIDE_Z] - self._touching > LIFT_CLEARANCE:
            state = LIFT_OFF
        elif self.flat and abs(data.qpos[FOOT_PITCH]) > ROLL_ANGLE:
            state = FOOT_ROLL
        elif self._sliding_speed() > self.slip_speed:
            state = SLIP
        elif force[2] > self.biped.friction_cone.f_max:
            state = OVERLOAD
        else:
            state = HELD
        start_x, start_q0 = self._start
        rolled = 0.0 if self.flat else self.foot_radius * (x[0] - start_q0)
        slip = float(data.qpos[SLIDE_X] - start_x + rolled)
        return PlantMeasurement(self._steps * self.physics_step, x, torque, grf, state, slip)

    def mass_matrix_and_bias(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """MuJoCo's mass matrix and bias forces on the standing coordinates at state x.

        The foot's slides are at rest; the run's state is not touched.

        Returns
        -------
        D : numpy.ndarray
            (n × n) rows and columns of the hinges, kg m².
        bias : numpy.ndarray
            (n,) Coriolis, centrifugal and gravity torques, N m.
        """
        x = self.biped.check_state(x)
        n = self.biped.n_links
        query = self._query
        query.qpos[:] = 0.0
        query.qvel[:] = 0.0
        query.qpos[SLIDE_Z] = self._touching
        query.qpos[self._hinges] = x[:n]
        query.qvel[self._hinges] = x[n:]
        self._mujoco.mj_forward(self.model, query)
        full = np.zeros((self.model.nv, self.model.nv))
        self._mujoco.mj_fullM(self.model, query, full)
        hinges = self._hinges
        return full[hinges, hinges].copy(), query.qfrc_bias[hinges].copy()
