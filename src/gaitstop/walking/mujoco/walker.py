"""The MuJoCo walker: the walker's state, torques and contact forces on the model of
:mod:`gaitstop.walking.mujoco.walker_mjcf`, and its dynamics held at the stance foot.

Measured with mujoco 4.0.1 (``tests/test_walking_mujoco.py``,
``scripts/results/walking_mujoco.md``, scratch runs):

- MuJoCo's mass matrix and bias forces, restricted to the walker's
  coordinates by holding the stance foot's centre (:meth:`MujocoWalker.
  walker_dynamics`), equal the Pinocchio walker's M(q) and h(q, q̇) to
  2.5e-14 and 5.5e-13 (400 seeded random states, either stance leg, angles
  within ±1 rad, rates of scale 3 rad/s); the motors give exactly B u.
- At rest in the post-impact posture (both feet down) the stance sphere
  settles at 1.7e-7 m. While walking, MuJoCo's contact constrains J q̈ and leaves the
  J̇ q̇ of the chain above the foot (up to about 1 m/s²) to its reference
  acceleration: where it points up, no depth holds the sphere's centre
  still (:meth:`MujocoWalker.reset` then leaves it at :data:`SHALLOW`), and
  the stance contact drops out for single physics steps at nanometre
  heights (about 2 % of the 1 kHz samples), its force made up at the next.
- With the default :data:`~gaitstop.walking.mujoco.walker_mjcf.WALKING_SOLREF`
  the landing foot stops in one physics step, the touchdown impulse's
  |P_T/P_N| is within 0.003 of the rigid impact map's and the stance foot
  slips under 5 µm per step. With the standing plant's critically damped
  solref the landing foot rebounds at e⁻² of its landing speed (up to
  0.4 mm, the walker airborne for about 13 ms) and skids v_t τ/2 ≈ 1 mm
  first: 1-6 mm of drift per step.
- The 5 mm spheres roll (their centres move by −r Δq0): the walk settles on
  a slightly quicker orbit than the pinned walker's, durations 0.6-2 %
  shorter after 10 steps, step lengths within 0.2 % (0.5 mm spheres: 0.2 %
  and 0.1 %).
"""

from __future__ import annotations

import numpy as np

from gaitstop.errors import StateError
from gaitstop.protocols import TIME_RESOLUTION
from gaitstop.sim.mjcf import contact_settings, import_mujoco
from gaitstop.walking.model.walker import Walker
from gaitstop.walking.mujoco.walker_mjcf import (
    ANGLES,
    LEGS,
    SLIDE_X,
    SLIDE_Z,
    WALKING_SOLREF,
    angle_map,
    check_leg,
    walker_mjcf,
)

SHALLOW = 1e-8
"""m: the least penetration :meth:`MujocoWalker.reset` sinks a stance foot to."""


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
        :data:`~gaitstop.walking.mujoco.walker_mjcf.WALKING_SOLREF` (the
        standing plant's is ``STANDING_SOLREF`` there).

    Attributes
    ----------
    walker : Walker
    friction_coefficient, foot_radius, physics_step : float
    solref : tuple of float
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
        mujoco = import_mujoco()
        mu = contact_settings(walker.friction_cone, friction_coefficient, foot_radius, physics_step)
        self.walker = walker
        self.friction_coefficient = float(mu)
        self.foot_radius = float(foot_radius)
        self.physics_step = float(physics_step)
        self.solref = (float(solref[0]), float(solref[1]))
        self.mjcf = walker_mjcf(
            walker.chain,
            walker.gravity,
            self.friction_coefficient,
            foot_radius,
            physics_step,
            self.solref,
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
    def n_links(self) -> int:
        """n, the walker's links and pinned coordinates (MuJoCo's free walker has n + 2)."""
        return self.walker.n_links

    def angle_map(self, stance_leg: int) -> np.ndarray:
        """A_s: qpos[2:] = A_s q with ``stance_leg`` in stance (see :func:`angle_map`)."""
        return self._angle_maps[check_leg(stance_leg)].copy()

    def motor_torques(self, u: np.ndarray, stance_leg: int) -> np.ndarray:
        """MuJoCo's motor torques (2k,) applying the walker's torques u (n − 1,), N m.

        The same power: τᵀ ψ̇ = uᵀ q̇[1:] (a signed permutation of u).
        """
        return self._torque_maps[check_leg(stance_leg)] @ u

    def walker_state(
        self, stance_leg: int, hinges: tuple[np.ndarray, np.ndarray] | None = None
    ) -> np.ndarray:
        """The walker's state x = (q, q̇) (2n,) with ``stance_leg`` in stance.

        From the hinges' (qpos[2:], qvel[2:]), default the run's.
        """
        angles, rates = (
            (self.data.qpos[ANGLES], self.data.qvel[ANGLES]) if hinges is None else hinges
        )
        inverse = self._inverse_maps[check_leg(stance_leg)]
        return np.concatenate([inverse @ angles, inverse @ rates])

    def foot_centre(self, leg: int, data=None) -> np.ndarray:
        """World (x, z) of the centre of leg ``leg``'s foot sphere, m (after kinematics)."""
        data = self.data if data is None else data
        return data.geom_xpos[self._feet[check_leg(leg)]][[0, 2]].copy()

    def foot_angle(self, leg: int, angles: np.ndarray | None = None) -> float:
        """Absolute angle of leg ``leg``'s foot body (its tibia), counter-clockwise, rad.

        From the hinge angles ``angles`` (qpos[2:]), default the run's.
        """
        angles = self.data.qpos[ANGLES] if angles is None else angles
        legs = self.walker.chain.joints_per_leg
        first = 1 + legs * check_leg(leg)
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
        n = self.n_links
        mapping = self._angle_maps[check_leg(stance_leg)]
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
        leg = check_leg(stance_leg)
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
