"""Guidance along the optimized path: the virtual fixture of paper 001 driven by the user's hand.

The dragged hand pulls the end effector through a spring-damper (the user's force F); the
fixture's admittance (eq. 17 of paper 001) and its phase law move the end effector and the
reference mu(s). Both come from :mod:`app.fixture`; this module only couples them to the gizmo
and draws the reference and the path's distance singularities (EDS), and removes them again.
"""

from __future__ import annotations

import numpy as np

from app.fixture import Admittance, ArcLengthPath, LqtConfig, make_phase_law
from app.gui.scene import COLOURS
from app.robot import PandaModel, solve_ik
from app.splines import OptimizationResult

__all__ = ["GUIDE_LAWS", "GuidanceSession"]

GUIDE_LAWS = {
    "lqt": "minimum-jerk LQT (smooth phase, passes singularities)",
    "gn": "Gauss-Newton closest point (eq. 7)",
    "vm": "virtual mechanism (eq. 18-20)",
}
DT = 0.001  # control period of the phase law [s]
HAND_STIFFNESS = 400.0  # the gizmo's pull on the end effector [N/m]
HAND_DAMPING = 20.0  # [N s/m]
EDS_NEAR_M = 0.25  # draw osculating centres closer than this to the path [m]


class GuidanceSession:
    """One guidance run along a result's constrained spline.

    Args:
        server: the viser server (draws the reference and the EDS points).
        model: the Panda (inverse kinematics of the guided end effector).
        result: the optimization whose path guides.
        method: the phase law, a key of GUIDE_LAWS.
        start: Shape (3,), the end effector at the start [m].
        q: Shape (7,), the arm's configuration at the start [rad].
    """

    def __init__(self, server, model: PandaModel, result: OptimizationResult, method: str, start, q) -> None:
        self.server, self.model = server, model
        self.path = ArcLengthPath.from_spline(result.position.spline)
        self.admittance = Admittance()
        self.x, self.v, self.q = np.array(start, float), np.zeros(3), np.array(q, float)
        self.method = method
        self.law = make_phase_law(method, self.path, DT, LqtConfig(c2=2.0))
        self.s = self.path.closest_phase(self.x)
        self.s_dot = 0.0
        self.law.reset(self.s)
        self.history: list[tuple[float, float, float]] = []
        grid = np.linspace(0, self.path.length, 400)
        centres = self.path.osculating_center(grid)
        near = np.linalg.norm(centres - self.path.position(grid), axis=1) < EDS_NEAR_M
        self.eds = None
        if near.any():
            self.eds = server.scene.add_point_cloud(
                "/guide/eds", centres[near].astype(np.float32), COLOURS["eds"], point_size=0.005
            )
        self.reference = server.scene.add_icosphere(
            "/guide/reference", radius=0.01, color=COLOURS["reference"], position=self.path.position(self.s)
        )

    def switch(self, method: str) -> None:
        """Change the phase law while guiding; the new law starts at the current phase."""
        if method != self.method:
            self.law = make_phase_law(method, self.path, DT, LqtConfig(c2=2.0))
            self.law.reset(self.s)
            self.method = method

    def step(self, hand: np.ndarray | None, seconds: float, now: float) -> np.ndarray:
        """Advance by ``seconds`` with the hand at ``hand`` Shape (3,) [m]; returns q Shape (7,)."""
        hand = self.x if hand is None else np.asarray(hand, float)
        for _ in range(max(1, int(round(seconds / DT)))):
            force = HAND_STIFFNESS * (hand - self.x) - HAND_DAMPING * self.v
            state = self.law.step(self.x, self.v)
            self.x, self.v = self.admittance.step(self.x, self.v, force, self.path.position(state.s), DT)  # eq. (17)
            self.s, self.s_dot = state.s, state.s_dot
        self.q, _ = solve_ik(self.model, self.x, None, self.q, tolerance=1e-5, max_iterations=10)
        self.reference.position = self.path.position(self.s)
        self.history.append((now, self.s, self.s_dot))
        del self.history[:-250]
        return self.q

    def close(self) -> None:
        """Remove everything guidance drew (no leftovers after leaving the mode)."""
        if self.eds is not None:
            self.eds.remove()
            self.eds = None
        self.reference.remove()
