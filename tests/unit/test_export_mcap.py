"""The ROS 2 MCAP export: read back with mcap and mcap-ros2-support, equal to the CSV columns."""

import io
import json

import numpy as np
import pytest
from support import RECORDINGS

from app.io import read_demonstration
from app.io.mcap import JOINT_TRAJECTORY_TOPIC, PATH_TOPIC, read_trajectory_mcap, trajectory_mcap
from app.robot import ExportConfig, Placement, robot_trajectory
from app.splines import optimize_demonstration


@pytest.fixture(scope="module")
def welding():
    result = optimize_demonstration(read_demonstration(RECORDINGS / "tilted_welding_synthetic.csv"))
    return robot_trajectory(result, ExportConfig(time_law="time-optimal", rate_hz=200.0))


def test_mcap_round_trip_holds_the_joint_trajectory_and_the_path(welding):
    """Every point's positions, velocities, accelerations and time, and every pose, read back unchanged."""
    data = trajectory_mcap(welding.columns, welding.joint_velocities, welding.joint_accelerations)
    messages = read_trajectory_mcap(data)
    c = welding.columns
    trajectory = messages[JOINT_TRAJECTORY_TOPIC]
    assert list(trajectory.joint_names) == [f"panda_joint{k}" for k in range(1, 8)]
    assert len(trajectory.points) == len(c["t"])
    q = np.column_stack([c[f"q{k}"] for k in range(1, 8)])
    for i in (0, 1, len(c["t"]) // 2, len(c["t"]) - 1):
        point = trajectory.points[i]
        np.testing.assert_array_equal(point.positions, q[i])
        np.testing.assert_array_equal(point.velocities, welding.joint_velocities[i])
        np.testing.assert_array_equal(point.accelerations, welding.joint_accelerations[i])
        seconds = point.time_from_start.sec + point.time_from_start.nanosec * 1e-9
        assert seconds == pytest.approx(c["t"][i] - c["t"][0], abs=1e-9)
    path = messages[PATH_TOPIC]
    assert path.header.frame_id == "panda_link0" and len(path.poses) == len(c["t"])
    k = len(c["t"]) // 3
    pose = path.poses[k].pose
    assert (pose.position.x, pose.position.y, pose.position.z) == (c["x"][k], c["y"][k], c["z"][k])
    assert (pose.orientation.w, pose.orientation.x) == (c["qw"][k], c["qx"][k])


def test_mcap_is_a_ros2_profile_file_with_standard_schemas(welding):
    """The plain mcap reader sees the ros2 profile, CDR channels and the two ROS 2 message types."""
    from mcap.reader import make_reader

    data = trajectory_mcap(welding.columns, welding.joint_velocities, welding.joint_accelerations, {"time_law": "x"})
    reader = make_reader(io.BytesIO(data))
    assert reader.get_header().profile == "ros2"
    summary = reader.get_summary()
    schemas = {s.name for s in summary.schemas.values()}
    assert schemas == {"trajectory_msgs/msg/JointTrajectory", "nav_msgs/msg/Path"}
    assert {ch.message_encoding for ch in summary.channels.values()} == {"cdr"}
    metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    assert {k: json.loads(v) for k, v in metadata["trajectory"].items()} == {"time_law": "x"}  # JSON text
    again = trajectory_mcap(welding.columns, welding.joint_velocities, welding.joint_accelerations, {"time_law": "x"})
    assert again == data  # the same trajectory gives the same bytes (no wall-clock times inside)


def test_mcap_of_an_unreachable_path_has_the_path_only():
    """Out of reach: the file still holds the Cartesian path, and no joint trajectory."""
    result = optimize_demonstration(read_demonstration(RECORDINGS / "obstacle_course_synthetic.csv"))
    trajectory = robot_trajectory(result, ExportConfig(placement=Placement((2.0, 0.0, 0.0))))
    messages = read_trajectory_mcap(trajectory_mcap(trajectory.columns))
    assert set(messages) == {PATH_TOPIC}
    assert len(messages[PATH_TOPIC].poses) == len(trajectory.columns["t"])
