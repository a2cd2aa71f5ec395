"""The exception tree of gaitstop.

Every error that gaitstop raises on bad input derives from :class:`GaitstopError`
and carries the offending names or values as fields, so that a caller can
report them or act on them without parsing the message.
"""

from __future__ import annotations

from collections.abc import Sequence


def _restore(cls: type, args: tuple, state: dict) -> GaitstopError:
    """An error rebuilt from its message and attributes (see :meth:`GaitstopError.__reduce__`)."""
    error = cls.__new__(cls)
    Exception.__init__(error, *args)
    error.__dict__.update(state)
    return error


class GaitstopError(Exception):
    """Root of every error gaitstop raises on purpose.

    Errors pickle with their message and attributes, whatever their
    constructor takes, so that they cross process boundaries (a sweep's or a
    study's workers report them instead of breaking the pool).
    """

    def __reduce__(self):
        return (_restore, (type(self), self.args, self.__dict__))


class RobotDescriptionError(GaitstopError):
    """A robot description cannot be turned into a standing model."""


class NotUrdfError(RobotDescriptionError):
    """The source is neither a built-in name, an existing file, nor URDF text.

    Attributes
    ----------
    source : str
        The (possibly shortened) source that was given.
    reason : str
        Why it was rejected.
    """

    def __init__(self, source: str, reason: str):
        self.source = source
        self.reason = reason
        super().__init__(f"not a URDF robot description ({reason}): {source!r}")


class XacroError(RobotDescriptionError):
    """A xacro description did not expand (a missing argument, an unknown macro, bad XML).

    Attributes
    ----------
    source : str
        The file (or "<xacro string>").
    reason : str
        xacro's message, which names the argument or macro.
    """

    def __init__(self, source: str, reason: str):
        self.source = source
        self.reason = reason
        super().__init__(f"{source}: xacro failed: {reason}")


class UnsupportedJointError(RobotDescriptionError):
    """A joint type the planar chain cannot represent (prismatic, planar, …)."""

    def __init__(self, joint: str, joint_type: str):
        self.joint = joint
        self.joint_type = joint_type
        super().__init__(
            f"joint {joint!r} has unsupported type {joint_type!r}; only revolute, "
            "continuous and fixed joints are supported (lock it with locked_joints)"
        )


class ClosedLoopError(RobotDescriptionError):
    """The kinematic graph is not a tree (a link with two parents, or a cycle)."""

    def __init__(self, link: str, detail: str):
        self.link = link
        super().__init__(f"closed kinematic loop at link {link!r}: {detail}")


class JointAxisError(RobotDescriptionError):
    """Joint axes are not parallel to the sagittal axis, or that axis is not horizontal."""

    def __init__(self, joint: str, axis: Sequence[float], detail: str):
        self.joint = joint
        self.axis = tuple(float(a) for a in axis)
        super().__init__(f"joint {joint!r} with world axis {self.axis}: {detail}")


class FootFrameError(RobotDescriptionError):
    """The stance (or swing) foot frame is unknown or cannot be chosen uniquely.

    Attributes
    ----------
    frame : str or None
        The requested frame, or None when auto-detection failed.
    candidates : tuple of str
        Frames that could have been meant.
    """

    def __init__(self, frame: str | None, candidates: Sequence[str], detail: str):
        self.frame = frame
        self.candidates = tuple(candidates)
        super().__init__(f"foot frame {frame!r}: {detail}; candidates: {list(self.candidates)}")


class FootGeometryError(RobotDescriptionError):
    """A flat foot cannot be made of the stance foot (no footprint, the ankle beside it).

    Attributes
    ----------
    foot : str
        The stance foot's link.
    """

    def __init__(self, foot: str, detail: str):
        self.foot = foot
        super().__init__(f"flat foot {foot!r}: {detail}")


class InertiaError(RobotDescriptionError):
    """A link has a non-positive mass or a rotational inertia that is not positive definite."""

    def __init__(self, link: str, detail: str):
        self.link = link
        super().__init__(f"link {link!r}: {detail}")


class ChainStructureError(RobotDescriptionError):
    """The robot does not reduce to a planar chain of at least two links."""

    def __init__(self, detail: str, names: Sequence[str] = ()):
        self.names = tuple(names)
        super().__init__(detail + (f": {list(self.names)}" if self.names else ""))


class PostureError(RobotDescriptionError):
    """The upright pose puts a joint outside its limits: the robot cannot stand in it."""

    def __init__(self, joint: str, posture: float, lower: float, upper: float):
        self.joint = joint
        self.posture = posture
        self.lower = lower
        self.upper = upper
        super().__init__(
            f"joint {joint!r} stands upright at {posture:.4g} rad, outside its limits"
            f" [{lower:.4g}, {upper:.4g}] rad: give a posture inside them (posture=..., the"
            " CLI's --posture)"
        )


class AsymmetricLegsError(RobotDescriptionError):
    """The two legs are not identical in the sagittal plane, so they cannot be merged."""

    def __init__(self, stance_joint: str, swing_joint: str, offset: float):
        self.stance_joint = stance_joint
        self.swing_joint = swing_joint
        self.offset = offset
        super().__init__(
            f"legs differ in the sagittal plane: joint {swing_joint!r} lies {offset:.3g} m "
            f"from its stance counterpart {stance_joint!r}"
        )


class StateError(GaitstopError):
    """A state or input has the wrong shape or non-finite entries."""

    def __init__(self, name: str, detail: str):
        self.name = name
        super().__init__(f"{name}: {detail}")


class InfeasibleStateError(GaitstopError):
    """The initial state cannot be held on the foot: blocked, or its GRF is outside the cone.

    Attributes
    ----------
    state : tuple of float
    grf : tuple of float or None
    """

    def __init__(self, state, detail: str, grf=None):
        self.state = tuple(float(s) for s in state)
        self.grf = None if grf is None else tuple(float(f) for f in grf)
        super().__init__(f"infeasible initial state {list(self.state)}: {detail}")


class OptionalDependencyError(GaitstopError, ImportError):
    """A feature needs a package that is not installed.

    Attributes
    ----------
    package : str
        The missing import.
    extra : str
        The gaitstop extra that installs it.
    """

    def __init__(self, package: str, extra: str, feature: str):
        self.package = package
        self.extra = extra
        super().__init__(
            f"{feature} needs the {package!r} package: pip install 'gaitstop[{extra}]'"
        )


class VideoError(GaitstopError):
    """A video cannot be recorded: no Chromium or chromedriver, or a page with no animation."""


class SettingError(GaitstopError, ValueError):
    """A run, perturbation or sweep setting is outside its allowed range.

    Attributes
    ----------
    name : str
        The setting.
    value : object
        What was given.
    """

    def __init__(self, name: str, value, allowed: str):
        self.name = name
        self.value = value
        super().__init__(f"{name} = {value!r}: {allowed}")


class WalkerStructureError(RobotDescriptionError):
    """The robot is not a planar walker: two identical legs joined at a torso.

    Attributes
    ----------
    names : tuple of str
        The links or joints at fault (may be empty).
    """

    def __init__(self, detail: str, names: Sequence[str] = ()):
        self.names = tuple(names)
        super().__init__(
            "not a planar walker: " + detail + (f": {list(self.names)}" if self.names else "")
        )


class GaitFileError(GaitstopError):
    """A gait file is missing or does not describe a gait of this walker.

    Attributes
    ----------
    path : str
    reason : str
    """

    def __init__(self, path: str, reason: str):
        self.path = path
        self.reason = reason
        super().__init__(f"gait file {path!r}: {reason}")


class StepFailureError(GaitstopError):
    """A simulated step did not end in a swing-foot impact (a fall, or no touchdown in time).

    Attributes
    ----------
    time : float
        Simulated time of the failure within the step, s.
    reason : str
    """

    def __init__(self, time: float, reason: str):
        self.time = float(time)
        self.reason = reason
        super().__init__(f"step failed at t = {self.time:.4g} s: {reason}")


class StoppingError(GaitstopError):
    """No stopping step exists from the stop command, nor after the allowed extra steps.

    Attributes
    ----------
    time : float
        Time of the last attempt from the walk's start, s.
    reason : str
    """

    def __init__(self, time: float, reason: str):
        self.time = float(time)
        self.reason = reason
        super().__init__(f"cannot stop at t = {self.time:.4g} s: {reason}")


class ProblemDefinitionError(GaitstopError, ValueError):
    """An optimal control problem posed to :class:`gaitstop.ddp.Problem` is malformed.

    A wrong shape, a cost that is not a scalar, an expression in symbols
    other than the state and the control, a non-finite initial state.

    Attributes
    ----------
    name : str
        The part of the problem at fault (``"x0"``, ``"running_cost"``, ...).
    detail : str
        What is wrong with it.
    """

    def __init__(self, name: str, detail: str):
        self.name = name
        self.detail = detail
        super().__init__(f"{name}: {detail}")


class UnsupportedConstraintError(GaitstopError):
    """A solver cannot hold a constraint of the problem the way it is posed.

    The compiled iLQR keeps control bounds by clipping and takes other rows
    only as relaxed barrier costs: asked for hard rows, it refuses instead of
    solving a different problem.

    Attributes
    ----------
    solver : str
    constraint : str
        The constraint's name.
    """

    def __init__(self, solver: str, constraint: str, detail: str):
        self.solver = solver
        self.constraint = constraint
        super().__init__(f"the {solver} solver cannot hold {constraint!r}: {detail}")


class GaitError(GaitstopError):
    """No checked periodic gait at a speed: the optimiser found none, or it failed its check.

    Attributes
    ----------
    speed : float
        m/s.
    reason : str
    """

    def __init__(self, speed: float, reason: str):
        self.speed = float(speed)
        self.reason = reason
        super().__init__(f"no walking gait at {self.speed:g} m/s: {reason}")
