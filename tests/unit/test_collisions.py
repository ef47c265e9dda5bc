"""Collisions of exported trajectories: the Panda with itself and with the table z = 0 of its base."""

import numpy as np
import pytest

from app.demonstration import Demonstration
from app.robot import PANDA_HOME, PANDA_LIMITS, ExportConfig, PandaModel, Placement, robot_trajectory
from app.robot.collisions import TABLE, CollisionChecker
from app.robot.reach import first_unreachable_sample
from app.splines import OptimizationConfig, optimize_demonstration


@pytest.fixture(scope="module")
def model():
    return PandaModel()


@pytest.fixture(scope="module")
def checker(model):
    return CollisionChecker(model)


def _lowest_point(model, q) -> float:
    """The lowest vertex of the Panda's collision meshes above the base, by its link poses (Pinocchio)."""
    import trimesh

    lowest = np.inf
    poses = model.link_poses(q)
    for mesh in model.meshes:
        if mesh.link in ("panda_link0",) or mesh.link not in poses:
            continue
        position, rotation = poses[mesh.link]
        vertices = trimesh.load(mesh.path, force="mesh").vertices
        from scipy.spatial.transform import Rotation

        local = Rotation.from_euler("xyz", mesh.rpy).apply(vertices) + mesh.position
        world = local @ np.asarray(rotation).T + position
        lowest = min(lowest, float(world[:, 2].min()))
    return lowest


def test_the_table_contact_agrees_with_the_meshes_lowest_point(model, checker):
    """Over random configurations, a link touches the table exactly when a vertex of its mesh (placed by
    Pinocchio's kinematics, an independent path) is below z = 0, up to the convex hull's tolerance."""
    rng = np.random.default_rng(3)
    agree = 0
    checked = 0
    for q in rng.uniform(PANDA_LIMITS.q_min, PANDA_LIMITS.q_max, size=(150, 7)):
        lowest = _lowest_point(model, q)
        if abs(lowest) < 0.005:
            continue  # within 5 mm of the table: the hull and the mesh may differ there
        checked += 1
        touches = any(TABLE in pair[:2] and "panda_link0" not in pair[:2] for pair in checker.contacts(q))
        agree += touches == (lowest < 0.0)
    assert checked > 100
    assert agree == checked


def test_the_ready_pose_and_small_motions_around_it_are_free(checker):
    rng = np.random.default_rng(4)
    assert checker.contacts(PANDA_HOME) == []
    assert checker.first_collision(PANDA_HOME + rng.normal(0.0, 0.05, size=(500, 7))) is None


def test_folding_the_wrist_onto_the_arm_is_a_self_collision(checker):
    """Joint 6 at its lower end folds the hand back onto link 5: a self-collision, not the table."""
    q = PANDA_HOME.copy()
    q[5] = PANDA_LIMITS.q_min[5]
    q[3] = PANDA_LIMITS.q_max[3]
    pairs = {tuple(sorted(p[:2])) for p in checker.contacts(q)}
    assert pairs and all(TABLE not in pair for pair in pairs), pairs


def _line(z: float) -> Demonstration:
    t = np.linspace(0.0, 4.0, 401)
    x = 0.45 + 0.1 * np.sin(2 * np.pi * t / 4.0)
    position = np.c_[x, 0.15 * (t / 4.0 - 0.5), np.full_like(t, z)]
    return Demonstration(t=t, position=position, stiffness=np.full_like(t, 0.5))


def test_a_path_through_the_table_reports_its_first_colliding_sample(model):
    """The tool 4 cm below the table top: the export names the first colliding sample and the pair;
    the same path 30 cm up has none. The sample named is the first whose hand is below the table."""
    config = OptimizationConfig(constraint="ball")
    low = robot_trajectory(optimize_demonstration(_line(0.3), config), ExportConfig(placement=Placement((0, 0, -0.34))))
    high = robot_trajectory(optimize_demonstration(_line(0.3), config), ExportConfig())
    assert high.collisions == [] and high.report()["collisions"] == []
    assert len(low.collisions) == 1
    hit = low.collisions[0]
    assert TABLE in hit["pair"]
    assert hit["t"] == pytest.approx(low.columns["t"][hit["index"]])
    assert low.report()["collisions"] == low.collisions


# Reach decided by the IK (app.robot.reach) --------------------------------------------------------


def test_the_first_unreachable_sample_is_where_a_second_solver_first_fails(model):
    """A line from in front of the robot out to 1.3 m: the sample named is unreachable for scipy's bounded
    least squares from 13 starts (an independent solver), and the sample before it is reachable."""
    from tests.unit.test_robot_trajectory import _reachable_by_bounded_least_squares

    position = np.c_[np.linspace(0.4, 1.3, 400), np.zeros(400), np.full(400, 0.4)]
    down = model.tool_pose(PANDA_HOME)[1]
    k = first_unreachable_sample(model, position)
    assert k is not None and 0 < k < 399
    assert not _reachable_by_bounded_least_squares(model, position[k], down)
    assert _reachable_by_bounded_least_squares(model, position[k - 1], down)
    assert first_unreachable_sample(model, position[:k]) is None
    # Placed 0.2 m farther out, the path leaves the reach 0.2 m earlier along it (90 samples of 2.26 mm).
    farther = first_unreachable_sample(model, position, placement=Placement((0.2, 0.0, 0.0)))
    assert abs((k - farther) - 0.2 / (0.9 / 399)) <= 2
