"""Kinesthetic teaching of the simulated Panda (paper 000 Sec. IV-C, eq. 17).

The user drags a virtual hand (the GUI's gizmo, or a scripted target); a spring-damper couples it
to the tool and produces the human wrench F_h, which acts on the robot physically (MuJoCo) and is
fed forward by the controller:

    tau = C(q, q_dot) q_dot + g(q) + J^T (F_PD + alpha F_h) + tau_null,

the compensation of Coriolis and gravity terms, a PD on the directions the task locks (here the
orientation, in the first experiment) with pure damping on the free ones (K_p = 0, x_ref_dot = 0),
and the feedforward alpha F_h that scales the inertia the user feels by 1 / (1 + alpha). A weak
posture term in the null space of the tool Jacobian keeps the redundant elbow where it was. Joint
torques are clipped to the Panda's limits (87 N m, 12 N m for the wrist).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from app.errors import InvalidParameterError
from app.parameters import check_bounds, parameter, specs
from app.robot.kinematics import orientation_error
from app.robot.model import PANDA_HOME, PandaModel

__all__ = ["SimulatedHuman", "TeachingConfig", "TeachingSimulation", "VirtualHand"]

_EYE7 = np.eye(7)
_NULL_EVERY = 10  # steps between refreshes of the null-space projector


@dataclass(frozen=True)
class TeachingConfig:
    """Gains of the teaching controller and of the virtual hand.

    Attributes:
        alpha: feedforward gain of the measured human wrench (eq. 17).
        lock_orientation: True keeps the tool orientation (first experiment), False lets the
            hand turn it (second experiment).
        damping_linear: K_d on the free translations [N s/m].
        stiffness_rotation, damping_rotation: K_p, K_d on a locked orientation [N m/rad], [N m s/rad].
        damping_rotation_free: K_d on a free orientation [N m s/rad].
        hand_stiffness, hand_damping: the virtual hand's coupling [N/m], [N s/m].
        hand_rotation_stiffness, hand_rotation_damping: its rotational coupling (free orientation).
        posture_stiffness, posture_damping: null-space posture [N m/rad], [N m s/rad].
    """

    alpha: float = parameter(2.0, "feedforward gain of the measured human wrench (eq. 17)", low=0.0)
    lock_orientation: bool = parameter(True, "keep the tool orientation (False: the hand turns it)")
    damping_linear: float = parameter(20.0, "K_d on the free translations", unit="N s/m", low=0.0)
    stiffness_rotation: float = parameter(300.0, "K_p on a locked orientation", unit="N m/rad", low=0.0)
    damping_rotation: float = parameter(8.0, "K_d on a locked orientation", unit="N m s/rad", low=0.0)
    damping_rotation_free: float = parameter(1.0, "K_d on a free orientation", unit="N m s/rad", low=0.0)
    hand_stiffness: float = parameter(1000.0, "the virtual hand's coupling stiffness", unit="N/m", low=0.0)
    hand_damping: float = parameter(30.0, "the virtual hand's coupling damping", unit="N s/m", low=0.0)
    hand_rotation_stiffness: float = parameter(
        20.0, "the virtual hand's rotational stiffness (free orientation)", unit="N m/rad", low=0.0
    )
    hand_rotation_damping: float = parameter(
        0.6, "the virtual hand's rotational damping (free orientation)", unit="N m s/rad", low=0.0
    )
    posture_stiffness: float = parameter(10.0, "null-space posture stiffness", unit="N m/rad", low=0.0)
    posture_damping: float = parameter(2.0, "null-space posture damping", unit="N m s/rad", low=0.0)

    def __post_init__(self) -> None:
        check_bounds(self)  # NaN, inf, text and negative gains, each with the field's range
        if not isinstance(self.lock_orientation, bool | np.bool_):
            shown = str(self.lock_orientation)[:40]
            raise InvalidParameterError(f"lock_orientation must be true or false, got {shown}")
        for spec in specs(TeachingConfig):
            if spec.numeric:
                object.__setattr__(self, spec.name, float(getattr(self, spec.name)))
            else:
                object.__setattr__(self, spec.name, bool(getattr(self, spec.name)))


@dataclass
class VirtualHand:
    """The target pose the user drags, and the spring-damper that turns it into a wrench.

    Attributes:
        position: Shape (3,), target position [m].
        rotation: Shape (3, 3), target rotation.
        velocity: Shape (3,), target velocity [m/s] (for the damper on relative velocity).
    """

    position: np.ndarray
    rotation: np.ndarray
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    angular_velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def wrench(self, config: TeachingConfig, p: np.ndarray, R: np.ndarray, twist: np.ndarray) -> np.ndarray:
        """F_h = [force; torque] on the tool [N, N m]."""
        force = config.hand_stiffness * (self.position - p) + config.hand_damping * (self.velocity - twist[:3])
        if config.lock_orientation:
            torque = np.zeros(3)  # the user only acts on the position
        else:
            torque = config.hand_rotation_stiffness * orientation_error(
                self.rotation, R
            ) + config.hand_rotation_damping * (self.angular_velocity - twist[3:])
        return np.concatenate([force, torque])


@dataclass
class SimulatedHuman:
    """Tremor and involuntary motions added to the hand target (seeded, reproducible).

    Tremor is 8-12 Hz with 1-3 mm amplitude per axis; involuntary jerks (4-8 mm, about 0.15 s)
    arrive at random, both smaller when the hand is stiffer (paper 000 Sec. VI-D).

    Attributes:
        seed: random seed.
        jerks_per_minute: mean rate of involuntary motions.
    """

    seed: int = 0
    jerks_per_minute: float = 3.0
    _rng: np.random.Generator = field(init=False, repr=False)
    _freq: np.ndarray = field(init=False, repr=False)
    _phase: np.ndarray = field(init=False, repr=False)
    _amplitude: np.ndarray = field(init=False, repr=False)
    _next_jerk: float = field(init=False, repr=False)
    _jerks: list = field(init=False, repr=False, default_factory=list)

    def __post_init__(self) -> None:
        self._rng = np.random.default_rng(self.seed)
        self._freq = self._rng.uniform(8.0, 12.0, 3)
        self._phase = self._rng.uniform(0, 2 * np.pi, 3)
        self._amplitude = self._rng.uniform(1e-3, 3e-3, 3) / np.sqrt(3)
        self._next_jerk = self._draw_wait()

    def _draw_wait(self) -> float:
        return float(self._rng.exponential(60.0 / self.jerks_per_minute)) if self.jerks_per_minute > 0 else np.inf

    def offset(self, t: float, stiffness: float) -> np.ndarray:
        """Displacement of the hand from its intended target at time t [m] (call with increasing t)."""
        calm = 1.2 - 0.6 * float(np.clip(stiffness, 0, 1))
        out = calm * self._amplitude * np.sin(2 * np.pi * self._freq * t + self._phase)
        while t >= self._next_jerk:
            direction = self._rng.normal(size=3)
            size = self._rng.uniform(4e-3, 8e-3) * calm / 1.2
            self._jerks.append((self._next_jerk, size * direction / np.linalg.norm(direction)))
            self._next_jerk += self._draw_wait()
        self._jerks = [(t0, d) for t0, d in self._jerks if t - t0 < 0.5]
        for t0, displacement in self._jerks:
            out = out + displacement * np.exp(-0.5 * ((t - t0 - 0.1) / 0.04) ** 2)
        return out


class TeachingSimulation:
    """The Panda in MuJoCo under the teaching controller, stepped at 1 kHz.

    Args:
        model: the Panda model.
        config: controller and hand gains.
        q0: initial configuration (default: the ready pose).
    """

    def __init__(self, model: PandaModel, config: TeachingConfig | None = None, q0: np.ndarray | None = None) -> None:
        import mujoco

        self._mujoco = mujoco
        self.model = model
        self.config = config or TeachingConfig()
        self.data = mujoco.MjData(model.mj_model)
        self.reset(PANDA_HOME if q0 is None else q0)

    def reset(self, q0: np.ndarray) -> None:
        """Put the arm at rest at q0 and the virtual hand on the tool."""
        self.data.qpos[:] = q0
        self.data.qvel[:] = 0.0
        self.data.time = 0.0
        self._mujoco.mj_forward(self.model.mj_model, self.data)
        self.posture = np.array(q0, dtype=float)
        p, R = self.model.tool_pose(q0)
        self.locked_rotation = R
        self.hand = VirtualHand(p, R)
        self.last_torque = np.zeros(7)
        self.last_wrench = np.zeros(6)
        self._steps = 0
        self._null = np.zeros((7, 7))

    @property
    def time(self) -> float:
        return float(self.data.time)

    @property
    def q(self) -> np.ndarray:
        return self.data.qpos.copy()

    def tool_pose(self) -> tuple[np.ndarray, np.ndarray]:
        return self.model.tool_pose(self.data.qpos)

    def step(self) -> None:
        """One physics step with the controller of eq. (17)."""
        cfg, model = self.config, self.model
        q, v = self.data.qpos.copy(), self.data.qvel.copy()
        p, R, J = model.tool_pose_and_jacobian(q)
        twist = J @ v
        f_h = self.hand.wrench(cfg, p, R, twist)
        f_pd = np.zeros(6)
        f_pd[:3] = -cfg.damping_linear * twist[:3]  # free directions: K_p = 0, x_ref_dot = 0
        if cfg.lock_orientation:
            f_pd[3:] = (
                cfg.stiffness_rotation * orientation_error(self.locked_rotation, R) - cfg.damping_rotation * twist[3:]
            )
        else:
            f_pd[3:] = -cfg.damping_rotation_free * twist[3:]
        if self._steps % _NULL_EVERY == 0:
            # The posture term is weak and slow: its null-space projector is refreshed every few steps.
            self._null = _EYE7 - J.T @ np.linalg.solve(J @ J.T, J)
        self._steps += 1
        posture = self._null @ (cfg.posture_stiffness * (self.posture - q) - cfg.posture_damping * v)
        tau = model.nonlinear_effects(q, v) + J.T @ (f_pd + cfg.alpha * f_h) + posture
        tau = np.clip(tau, -model.effort_limits, model.effort_limits)
        self.data.ctrl[:] = tau
        self.data.qfrc_applied[:] = J.T @ f_h  # the user's push acts on the arm
        self._mujoco.mj_step(model.mj_model, self.data)
        self.last_torque, self.last_wrench = tau, f_h
