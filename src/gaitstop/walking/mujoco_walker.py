"""A MuJoCo model of the planar walker: two physical legs on sphere feet, floating at the torso.

An independent plant for walking (thesis §3.7): the same
:class:`~gaitstop.walking.walker_chain.WalkerChain` written to MJCF in code,
floating in the sagittal plane with nothing pinned. The model is fixed while
the legs swap roles each step, so it is rooted at the torso, which both legs
hang from the same way:

- root ``torso``: slides ``torso_x``, ``torso_z`` (the hip point, world x
  forward and z up) and hinge ``torso_angle`` about −y (the torso's absolute
  angle φ_k, counter-clockwise, 0 upright as at zero configuration);
- physical leg ℓ ∈ {0, 1}: bodies ``leg{ℓ}_link{j}``, j = 1 … k from the hip
  down, on hinges ``leg{ℓ}_joint{j}`` about −y whose angle is the body's
  absolute angle minus its parent's (ψ, counter-clockwise); the last body
  carries the sphere ``leg{ℓ}_foot`` centred on the walker's foot point.

Both legs take the swing leg's geometry (bodies k + 1 … n − 1 of the chain);
:func:`~gaitstop.walking.walker_chain.reduce_to_walker` has checked that the
stance leg mirrors it. qpos = qvel = (torso_x, torso_z, torso_angle, leg 0's
ψ from the hip down, leg 1's ψ from the hip down), n + 2 entries.

With physical leg s as the stance leg the walker's coordinates q (n,) map
linearly onto the angles qpos[2:] = A_s q (:meth:`MujocoWalker.angle_map`):
the torso angle is φ_k = Σ_{i ≤ k} ε_i q_i; the stance leg's joint j is
−ε_{k−j+1} q_{k−j+1} (walked from the foot up, the other way round), the
swing leg's ε_{k+j} q_{k+j}. Velocities map by the same A_s, the walker's
torques u onto the motors by A_s⁻ᵀ B, and the two labellings are related by
the walker's relabelling: A_{1−s} R = A_s. The walker's state is read from
the angles alone; the feet's positions only from the slides.

The ground contact copies :mod:`gaitstop.sim.mujoco_plant`: elliptic cone,
``impratio`` 10, 30 no-slip iterations, ``solref`` 0.001 1, ``solimp`` 0.99
0.999 0.0005, μ the walker's cone's, sphere radius 5 mm. Only the feet touch
the ground (not each other); the links have no geometry. The motors are plain
(torque = ctrl), the walking controllers commanding torques directly.

Measured with mujoco 4.0.1 (``tests/test_walking_mujoco.py``):

- MuJoCo's mass matrix and bias forces, restricted to the walker's
  coordinates by holding the stance foot's centre (:meth:`MujocoWalker.
  walker_dynamics`), equal the Pinocchio walker's M(q) and h(q, q̇) to
  1e-13 at seeded random states (either stance leg, rates up to 3 rad/s).
- The settled penetration of a stance foot carrying RABBIT's weight is
  1.2e-7 m, as for the standing plant.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

from gaitstop.errors import SettingError, StateError
from gaitstop.sim.mujoco_plant import (
    CONTACT_SOLIMP,
    CONTACT_SOLREF,
    _import_mujoco,
    _numbers,
    _plane_point,
)
from gaitstop.sim.plant import TIME_RESOLUTION
from gaitstop.walking.walker import Walker
from gaitstop.walking.walker_chain import WalkerChain

SHALLOW = 1e-8
"""m: the least penetration :meth:`MujocoWalker.reset` sinks a stance foot to."""
LEGS = (0, 1)
"""The physical legs; leg 0 is the stance leg of the walker's labelling at the start."""
SLIDE_X, SLIDE_Z, TORSO_ANGLE = 0, 1, 2
"""qpos and qvel entries of the hip's slides and the torso's hinge."""
STANDING_SOLREF = tuple(float(value) for value in CONTACT_SOLREF.split())
"""The standing plant's contact time constant (s) and damping ratio (0.001 s, 1)."""
WALKING_SOLREF = (2.0 * TIME_RESOLUTION, 0.001 / (2.0 * TIME_RESOLUTION))
"""The walking default (0.2 ms, 5): the standing plant's stiffness, its velocity removed in 0.1 ms.

MuJoCo's contact follows ÿ = −b ẏ − k y with b = 2/τ and k = 1/(τ ζ)²: τ at
MuJoCo's floor of two physics steps makes b Δt = 1, so a landing foot's
contact-point velocity is removed in one physics step, as by the rigid
impact map, and ζ = 5 keeps k = 1e6 s⁻² of the standing plant's (0.001 s, 1).
"""
ANGLES = slice(2, None)
"""qpos and qvel entries of the n hinge angles (torso, then each leg from the hip down)."""


def walker_mjcf(
    chain: WalkerChain,
    gravity: float,
    friction_coefficient: float,
    foot_radius: float,
    physics_step: float,
    solref: tuple[float, float],
) -> str:
    """MJCF text of the walker floating at the torso, two sphere feet on the ground plane.

    Parameters
    ----------
    chain : WalkerChain
        Masses, centres of mass, inertias and joint points at zero configuration.
    gravity : float
        m/s², along −z.
    friction_coefficient : float
        Coulomb μ of the feet on the ground.
    foot_radius : float
        Radius of the foot spheres, m; each centred on its foot point.
    physics_step : float
        MuJoCo's time step, s.
    solref : tuple of float
        The contact's time constant (s) and damping ratio.

    Returns
    -------
    str
        The model; qpos as in the module docstring, one motor per leg hinge
        (``leg{ℓ}_motor{j}``, leg 0 first).
    """
    legs, torso = chain.joints_per_leg, chain.torso
    root = ET.Element("mujoco", model=f"{chain.name}_walker")
    ET.SubElement(root, "compiler", angle="radian", inertiafromgeom="false")
    ET.SubElement(
        root,
        "option",
        timestep=repr(float(physics_step)),
        gravity=_numbers(0.0, 0.0, -gravity),
        cone="elliptic",
        impratio="10",
        noslip_iterations="30",
    )
    contact = {
        "friction": _numbers(friction_coefficient, 0.0, 0.0),
        "condim": "3",
        "solref": _numbers(*solref),
        "solimp": CONTACT_SOLIMP,
    }
    world = ET.SubElement(root, "worldbody")
    ground = {
        "name": "ground",
        "type": "plane",
        "size": "0 0 1",
        "contype": "0",
        "conaffinity": "1",
    }
    ET.SubElement(world, "geom", **ground, **contact)
    hip = chain.joint_points[torso]
    body = ET.SubElement(world, "body", name="torso", pos="0 0 0")
    for name, kind, axis in (
        ("torso_x", "slide", "1 0 0"),
        ("torso_z", "slide", "0 0 1"),
        ("torso_angle", "hinge", "0 -1 0"),
    ):
        ET.SubElement(body, "joint", name=name, type=kind, axis=axis)
    _inertial(body, chain, torso, hip)
    for leg in LEGS:
        parent, parent_point = body, hip
        for depth in range(1, legs + 1):
            index = torso + depth
            point = chain.joint_points[index]
            link = ET.SubElement(
                parent, "body", name=f"leg{leg}_link{depth}", pos=_plane_point(point - parent_point)
            )
            ET.SubElement(link, "joint", name=f"leg{leg}_joint{depth}", type="hinge", axis="0 -1 0")
            _inertial(link, chain, index, point)
            parent, parent_point = link, point
        ET.SubElement(
            parent,
            "geom",
            name=f"leg{leg}_foot",
            type="sphere",
            size=repr(float(foot_radius)),
            pos=_plane_point(chain.swing_foot_point - parent_point),
            contype="1",
            conaffinity="0",
            **contact,
        )
    actuator = ET.SubElement(root, "actuator")
    for leg in LEGS:
        for depth in range(1, legs + 1):
            ET.SubElement(
                actuator, "motor", name=f"leg{leg}_motor{depth}", joint=f"leg{leg}_joint{depth}"
            )
    return ET.tostring(root, encoding="unicode")


def _inertial(body: ET.Element, chain: WalkerChain, index: int, origin: np.ndarray) -> None:
    inertia = float(chain.inertias[index])
    ET.SubElement(
        body,
        "inertial",
        pos=_plane_point(chain.coms[index] - origin),
        mass=repr(float(chain.masses[index])),
        diaginertia=_numbers(inertia, inertia, inertia),
    )


def angle_map(chain: WalkerChain, stance_leg: int) -> np.ndarray:
    """A_s (n × n): MuJoCo's hinge angles qpos[2:] = A_s q with physical leg s in stance.

    Raises
    ------
    SettingError
        ``stance_leg`` is not 0 or 1.
    """
    if stance_leg not in LEGS:
        raise SettingError("stance_leg", stance_leg, "0 or 1")
    n, legs, torso = chain.n_bodies, chain.joints_per_leg, chain.torso
    directions = chain.joint_directions
    mapping = np.zeros((n, n))
    mapping[0, : torso + 1] = directions[: torso + 1]
    stance_rows = 1 + legs * stance_leg
    swing_rows = 1 + legs * (1 - stance_leg)
    for depth in range(1, legs + 1):
        stance_joint, swing_joint = torso - depth + 1, torso + depth
        mapping[stance_rows + depth - 1, stance_joint] = -directions[stance_joint]
        mapping[swing_rows + depth - 1, swing_joint] = directions[swing_joint]
    return mapping


class MujocoWalker:
    """The walker simulated by MuJoCo: floating, both feet free to slip, lift and touch down.

    Parameters
    ----------
    walker : Walker
        Its chain and gravity build the model; its cone's μ is the default friction.
    friction_coefficient : float, optional
        μ of the feet on the ground; default the walker's cone's μ.
    foot_radius : float
        Radius of the foot spheres, m.
    physics_step : float
        MuJoCo's time step, s; a divisor of
        :data:`~gaitstop.sim.plant.TIME_RESOLUTION`.
    solref : tuple of float
        The contact's time constant (s) and damping ratio; default
        :data:`WALKING_SOLREF` (the standing plant's is :data:`STANDING_SOLREF`).

    Attributes
    ----------
    walker : Walker
    friction_coefficient, foot_radius, physics_step : float
    mjcf : str
    model, data
        MuJoCo's ``MjModel`` and ``MjData`` of the run.

    Raises
    ------
    OptionalDependencyError
        mujoco is not installed.
    SettingError
        ``physics_step`` does not divide 0.1 ms, or the radius or μ is not positive.
    """

    def __init__(
        self,
        walker: Walker,
        *,
        friction_coefficient: float | None = None,
        foot_radius: float = 0.005,
        physics_step: float = TIME_RESOLUTION,
        solref: tuple[float, float] = WALKING_SOLREF,
    ):
        mujoco = _import_mujoco()
        substeps = TIME_RESOLUTION / physics_step
        if not (physics_step > 0.0 and abs(substeps - round(substeps)) < 1e-6):
            raise SettingError("physics_step", physics_step, f"must divide {TIME_RESOLUTION} s")
        mu = walker.friction_cone.mu if friction_coefficient is None else friction_coefficient
        if not (mu > 0.0 and foot_radius > 0.0):
            raise SettingError(
                "friction_coefficient, foot_radius", (mu, foot_radius), "must be positive"
            )
        self.walker = walker
        self.friction_coefficient = float(mu)
        self.foot_radius = float(foot_radius)
        self.physics_step = float(physics_step)
        self.mjcf = walker_mjcf(
            walker.chain,
            walker.gravity,
            self.friction_coefficient,
            foot_radius,
            physics_step,
            solref,
        )
        self._mujoco = mujoco
        self.model = mujoco.MjModel.from_xml_string(self.mjcf)
        self.data = mujoco.MjData(self.model)
        self._query = mujoco.MjData(self.model)
        self._feet = tuple(self.model.geom(f"leg{leg}_foot").id for leg in LEGS)
        self._tibias = tuple(int(self.model.geom_bodyid[foot]) for foot in self._feet)
        self._angle_maps = tuple(angle_map(walker.chain, leg) for leg in LEGS)
        self._inverse_maps = tuple(np.linalg.inv(mapping) for mapping in self._angle_maps)
        self._torque_maps = tuple(
            np.linalg.solve(mapping.T, walker.actuation)[1:] for mapping in self._angle_maps
        )
        self._jacobian = np.zeros((3, self.model.nv))

    @property
    def n_coordinates(self) -> int:
        """n, the walker's coordinates (MuJoCo has n + 2)."""
        return self.walker.n_coordinates

    def angle_map(self, stance_leg: int) -> np.ndarray:
        """A_s: qpos[2:] = A_s q with ``stance_leg`` in stance (see :func:`angle_map`)."""
        return self._angle_maps[_check_leg(stance_leg)].copy()

    def motor_torques(self, u: np.ndarray, stance_leg: int) -> np.ndarray:
        """MuJoCo's motor torques (2k,) applying the walker's torques u (n − 1,), N m.

        The same power: τᵀ ψ̇ = uᵀ q̇[1:] (a signed permutation of u).
        """
        return self._torque_maps[_check_leg(stance_leg)] @ u

    def walker_state(self, stance_leg: int, data=None) -> np.ndarray:
        """The walker's state x = (q, q̇) (2n,) of the run (or of ``data``) with ``stance_leg``."""
        data = self.data if data is None else data
        inverse = self._inverse_maps[_check_leg(stance_leg)]
        return np.concatenate([inverse @ data.qpos[ANGLES], inverse @ data.qvel[ANGLES]])

    def foot_centre(self, leg: int, data=None) -> np.ndarray:
        """World (x, z) of the centre of leg ``leg``'s foot sphere, m (after kinematics)."""
        data = self.data if data is None else data
        return data.geom_xpos[self._feet[_check_leg(leg)]][[0, 2]].copy()

    def foot_angle(self, leg: int, angles: np.ndarray | None = None) -> float:
        """Absolute angle of leg ``leg``'s foot body (its tibia), counter-clockwise, rad.

        From the hinge angles ``angles`` (qpos[2:]), default the run's.
        """
        angles = self.data.qpos[ANGLES] if angles is None else angles
        legs = self.walker.chain.joints_per_leg
        first = 1 + legs * _check_leg(leg)
        return float(angles[0] + np.sum(angles[first : first + legs]))

    def rolling_position(self, leg: int, angles: np.ndarray | None = None) -> float:
        """World x of leg ``leg``'s foot centre plus r times its tibia's angle, m.

        Constant while the sphere rolls without slipping: its changes are the
        contact point's slip. The centre from the current kinematics, the
        angle from ``angles`` (default the run's qpos[2:]).
        """
        return float(self.foot_centre(leg)[0] + self.foot_radius * self.foot_angle(leg, angles))

    def place(
        self,
        x: np.ndarray,
        stance_leg: int,
        *,
        foot_x: float = 0.0,
        foot_height: float | None = None,
        rolling: bool = True,
        data=None,
    ) -> None:
        """Set qpos and qvel from the walker state x with ``stance_leg``'s foot at ``foot_x``.

        Parameters
        ----------
        x : numpy.ndarray
            Walker state (2n,).
        stance_leg : int
        foot_x : float
            World x of the stance foot sphere's centre, m.
        foot_height : float, optional
            World z of that centre, m; default the radius (the sphere touching).
        rolling : bool
            True: the sphere's lowest point is at rest (its centre moves at
            −r q̇0, rolling); False: the centre is at rest (the walker's pin).
        data : mujoco.MjData, optional
            Default the run's.

        Raises
        ------
        StateError
            x has the wrong shape or non-finite entries.
        """
        mujoco = self._mujoco
        data = self.data if data is None else data
        x = self.walker.check_state(x, "x")
        n = self.n_coordinates
        mapping = self._angle_maps[_check_leg(stance_leg)]
        data.qpos[:] = 0.0
        data.qvel[:] = 0.0
        data.qpos[ANGLES] = mapping @ x[:n]
        data.qvel[ANGLES] = mapping @ x[n:]
        mujoco.mj_kinematics(self.model, data)
        mujoco.mj_comPos(self.model, data)
        height = self.foot_radius if foot_height is None else foot_height
        centre = self.foot_centre(stance_leg, data)
        data.qpos[SLIDE_X] = foot_x - centre[0]
        data.qpos[SLIDE_Z] = height - centre[1]
        centre_velocity = self._point_jacobian(stance_leg, data) @ data.qvel
        target = -self.foot_radius * x[n] if rolling else 0.0
        data.qvel[SLIDE_X] = target - centre_velocity[0]
        data.qvel[SLIDE_Z] = -centre_velocity[1]
        mujoco.mj_forward(self.model, data)

    def reset(
        self, x0: np.ndarray, stance_leg: int, torque0: np.ndarray, *, foot_x: float = 0.0
    ) -> None:
        """Start the run at x0 with torques torque0, ``stance_leg``'s foot on the ground at foot_x.

        The stance sphere rolls (its lowest point at rest) and is sunk to the
        penetration at which its centre has no vertical acceleration (secant
        iterations, as :meth:`gaitstop.sim.mujoco_plant.MujocoPlant.reset`).
        When the centre accelerates upwards already at :data:`SHALLOW`
        penetration, the state lifts the sphere at any depth (MuJoCo's contact
        leaves out the J̇ q̇ of the chain above the foot, which the walker's
        motion makes up to about 1 m/s²) and it is left there.

        Raises
        ------
        StateError
            x0 or torque0 has the wrong shape or non-finite entries.
        """
        self._mujoco.mj_resetData(self.model, self.data)
        self.data.ctrl[:] = self.motor_torques(self.check_torque(torque0, "torque0"), stance_leg)

        def vertical_acceleration(height: float) -> float:
            self.place(x0, stance_leg, foot_x=foot_x, foot_height=height)
            return self.foot_acceleration(stance_leg)[1]

        shallow = self.foot_radius - SHALLOW
        low, high = self.foot_radius - 1e-6, shallow
        acceleration_low = vertical_acceleration(low)
        acceleration_high = vertical_acceleration(high)
        if acceleration_high >= 0.0:
            return
        for _ in range(8):
            if acceleration_high == acceleration_low or abs(acceleration_high) < 1e-12:
                break
            slope = (acceleration_high - acceleration_low) / (high - low)
            low, acceleration_low = high, acceleration_high
            high = min(high - acceleration_high / slope, shallow)
            acceleration_high = vertical_acceleration(high)

    def forward(self) -> None:
        """Recompute the run's kinematics, contacts and forces at its current state."""
        self._mujoco.mj_forward(self.model, self.data)

    def advance(self, motor_torques: np.ndarray) -> None:
        """One physics step of the run with the motors at ``motor_torques`` (2k,), N m.

        Afterwards qpos, qvel and time are the new state's; the kinematics,
        contacts and contact forces those of the state the step started from.
        """
        self.data.ctrl[:] = motor_torques
        self._mujoco.mj_step(self.model, self.data)

    @property
    def diverged(self) -> bool:
        """MuJoCo found non-finite accelerations in the run (and reset its state)."""
        return self.data.warning[self._mujoco.mjtWarning.mjWARN_BADQACC].number > 0

    def check_torque(self, u: np.ndarray, name: str = "u") -> np.ndarray:
        """``u`` as a float array of shape (n − 1,), or :class:`StateError`."""
        u = np.asarray(u, dtype=float)
        if u.shape != (self.walker.n_inputs,):
            raise StateError(name, f"expected shape ({self.walker.n_inputs},), got {u.shape}")
        if not np.all(np.isfinite(u)):
            raise StateError(name, "non-finite entries")
        return u

    def _point_jacobian(self, leg: int, data, point: np.ndarray | None = None) -> np.ndarray:
        """(x, z) rows of the Jacobian of a point on leg ``leg``'s foot body (default: centre)."""
        point = data.geom_xpos[self._feet[leg]] if point is None else point
        self._mujoco.mj_jac(self.model, data, self._jacobian, None, point, self._tibias[leg])
        return self._jacobian[[0, 2]].copy()

    def _point_jacobian_rate(self, leg: int, data) -> np.ndarray:
        """(x, z) rows of J̇ of leg ``leg``'s foot centre at the current qvel."""
        point = data.geom_xpos[self._feet[leg]]
        self._mujoco.mj_jacDot(self.model, data, self._jacobian, None, point, self._tibias[leg])
        return self._jacobian[[0, 2]].copy()

    def foot_acceleration(self, leg: int, data=None) -> np.ndarray:
        """World (ẍ, z̈) of leg ``leg``'s foot centre at the forward-computed qacc, m/s²."""
        data = self.data if data is None else data
        return self._point_jacobian(leg, data) @ data.qacc + (
            self._point_jacobian_rate(leg, data) @ data.qvel
        )

    def contact_point_velocity(self, leg: int) -> np.ndarray:
        """World (ẋ, ż) of the material point at the bottom of leg ``leg``'s sphere, m/s.

        Zero while the sphere rolls on the ground without slipping.
        """
        data = self.data
        lowest = data.geom_xpos[self._feet[leg]] - np.array([0.0, 0.0, self.foot_radius])
        return self._point_jacobian(leg, data, lowest) @ data.qvel

    def sliding_speed(self, leg: int) -> float:
        """Horizontal speed (m/s) of the material point at the bottom of leg ``leg``'s sphere."""
        return float(abs(self.contact_point_velocity(leg)[0]))

    def foot_contacts(self, leg: int) -> list[int]:
        """Indices of the run's active contacts that involve leg ``leg``'s foot."""
        data, foot = self.data, self._feet[leg]
        return [
            index
            for index in range(data.ncon)
            if data.contact[index].efc_address >= 0
            and foot in (data.contact[index].geom1, data.contact[index].geom2)
        ]

    def ground_force(self, leg: int) -> np.ndarray:
        """(F_T, F_N) the ground exerts on leg ``leg``'s foot in the run's contacts, N."""
        data, foot = self.data, self._feet[leg]
        force, wrench = np.zeros(3), np.zeros(6)
        for index in self.foot_contacts(leg):
            contact = data.contact[index]
            self._mujoco.mj_contactForce(self.model, data, index, wrench)
            world = contact.frame.reshape(3, 3).T @ wrench[:3]
            force += world if contact.geom2 == foot else -world
        return force[[0, 2]]

    def walker_dynamics(
        self, x: np.ndarray, stance_leg: int
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """MuJoCo's dynamics restricted to the walker's coordinates, the stance foot's centre held.

        With the centre c held, qvel = T q̇ with T = [−J_c A_s; A_s] (J_c the
        centre's Jacobian on the hinges) and qacc = T q̈ + (−J̇_c qvel, 0), so
        the walker's M = Tᵀ M_mj T, h = Tᵀ (bias_mj + M_mj (−J̇_c qvel, 0))
        and B = Tᵀ [0; A_s⁻ᵀ B]. The run's state is not touched.

        Returns
        -------
        mass : numpy.ndarray
            (n × n), kg m².
        bias : numpy.ndarray
            (n,) Coriolis, centrifugal and gravity torques, N m.
        actuation : numpy.ndarray
            (n × (n − 1)): the generalised forces of the walker's torques through the motors.
        """
        mujoco, query = self._mujoco, self._query
        leg = _check_leg(stance_leg)
        self.place(x, leg, rolling=False, foot_height=1.0, data=query)
        nv, mapping = self.model.nv, self._angle_maps[leg]
        transform = np.vstack([-self._point_jacobian(leg, query)[:, ANGLES] @ mapping, mapping])
        drift = np.zeros(nv)
        drift[[SLIDE_X, SLIDE_Z]] = -self._point_jacobian_rate(leg, query) @ query.qvel
        full = np.zeros((nv, nv))
        mujoco.mj_fullM(self.model, query, full)
        motors = np.zeros((nv, self.walker.n_inputs))
        motors[3:] = self._torque_maps[leg]
        return (
            transform.T @ full @ transform,
            transform.T @ (query.qfrc_bias + full @ drift),
            transform.T @ motors,
        )


def _check_leg(leg: int) -> int:
    if leg not in LEGS:
        raise SettingError("stance_leg", leg, "0 or 1")
    return int(leg)
