"""The trajectory as ROS 2 messages in an MCAP file (readable by ROS 2 tools and Foxglove).

Two topics, one message each, CDR-encoded under the MCAP ``ros2`` profile (mcap-ros2-support):
- ``/joint_trajectory``: ``trajectory_msgs/msg/JointTrajectory`` with joint names
  panda_joint1..7 and one point per sample (positions [rad], velocities [rad/s], accelerations
  [rad/s^2], time_from_start); absent when the path is out of the Panda's reach.
- ``/path``: ``nav_msgs/msg/Path``, the tool poses in the frame ``panda_link0`` (the base).
Message and log times are 0 (the trajectory is a plan, not a recording), so a file is the same
bytes every time. The schemas are the ROS 2 (Humble) message definitions, concatenated as rosbag2
stores them.
"""

from __future__ import annotations

import io
import json

import numpy as np

__all__ = ["JOINT_TRAJECTORY_TOPIC", "PATH_TOPIC", "read_trajectory_mcap", "trajectory_mcap"]

JOINT_TRAJECTORY_TOPIC = "/joint_trajectory"
PATH_TOPIC = "/path"
BASE_FRAME = "panda_link0"
JOINT_NAMES = tuple(f"panda_joint{k}" for k in range(1, 8))
_SEPARATOR = "=" * 80

_HEADER = """MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
"""
_TIME = """MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
"""
_DURATION = """MSG: builtin_interfaces/Duration
int32 sec
uint32 nanosec
"""

JOINT_TRAJECTORY_SCHEMA = "\n".join(
    [
        "std_msgs/Header header\nstring[] joint_names\ntrajectory_msgs/JointTrajectoryPoint[] points",
        _SEPARATOR,
        _HEADER,
        _SEPARATOR,
        _TIME,
        _SEPARATOR,
        """MSG: trajectory_msgs/JointTrajectoryPoint
float64[] positions
float64[] velocities
float64[] accelerations
float64[] effort
builtin_interfaces/Duration time_from_start
""",
        _SEPARATOR,
        _DURATION,
    ]
)

PATH_SCHEMA = "\n".join(
    [
        "std_msgs/Header header\ngeometry_msgs/PoseStamped[] poses",
        _SEPARATOR,
        _HEADER,
        _SEPARATOR,
        _TIME,
        _SEPARATOR,
        "MSG: geometry_msgs/PoseStamped\nstd_msgs/Header header\ngeometry_msgs/Pose pose\n",
        _SEPARATOR,
        "MSG: geometry_msgs/Pose\ngeometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n",
        _SEPARATOR,
        "MSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n",
        _SEPARATOR,
        "MSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
    ]
)


def _stamp(seconds: float) -> dict:
    nanoseconds = int(round(float(seconds) * 1e9))
    return {"sec": nanoseconds // 1_000_000_000, "nanosec": nanoseconds % 1_000_000_000}


def trajectory_mcap(
    columns: dict[str, np.ndarray],
    joint_velocities: np.ndarray | None = None,
    joint_accelerations: np.ndarray | None = None,
    metadata: dict | None = None,
) -> bytes:
    """The MCAP file of a trajectory.

    Args:
        columns: trajectory CSV columns, each shape (k,): t [s], x, y, z [m], optionally
            qw, qx, qy, qz, and q1..q7 [rad] (the joint trajectory is written when present).
        joint_velocities: Shape (k, 7) [rad/s], or None (then not written).
        joint_accelerations: Shape (k, 7) [rad/s^2], or None.
        metadata: values stored as JSON text in the file's ``trajectory`` metadata record.

    Returns:
        The file's bytes.
    """
    from mcap_ros2.writer import Writer

    t = np.asarray(columns["t"], dtype=float)
    from_start = t - t[0]
    buffer = io.BytesIO()
    writer = Writer(buffer)
    header = {"stamp": _stamp(0.0), "frame_id": BASE_FRAME}
    if "q1" in columns:
        q = np.column_stack([columns[f"q{k}"] for k in range(1, 8)])
        points = []
        for i in range(len(t)):
            points.append(
                {
                    "positions": q[i].tolist(),
                    "velocities": [] if joint_velocities is None else joint_velocities[i].tolist(),
                    "accelerations": [] if joint_accelerations is None else joint_accelerations[i].tolist(),
                    "effort": [],
                    "time_from_start": _stamp(from_start[i]),
                }
            )
        schema = writer.register_msgdef("trajectory_msgs/msg/JointTrajectory", JOINT_TRAJECTORY_SCHEMA)
        message = {"header": header, "joint_names": list(JOINT_NAMES), "points": points}
        writer.write_message(JOINT_TRAJECTORY_TOPIC, schema, message, log_time=0, publish_time=0)
    if "qw" in columns:
        quaternion = np.column_stack([columns[k] for k in ("qx", "qy", "qz", "qw")])
    else:
        quaternion = np.tile([0.0, 0.0, 0.0, 1.0], (len(t), 1))
    position = np.column_stack([columns["x"], columns["y"], columns["z"]])
    poses = [
        {
            "header": {"stamp": _stamp(from_start[i]), "frame_id": BASE_FRAME},
            "pose": {
                "position": dict(zip("xyz", position[i].tolist(), strict=True)),
                "orientation": dict(zip("xyzw", quaternion[i].tolist(), strict=True)),
            },
        }
        for i in range(len(t))
    ]
    schema = writer.register_msgdef("nav_msgs/msg/Path", PATH_SCHEMA)
    writer.write_message(PATH_TOPIC, schema, {"header": header, "poses": poses}, log_time=0, publish_time=0)
    if metadata:
        writer.add_metadata("trajectory", {str(k): json.dumps(v, default=str) for k, v in metadata.items()})
    writer.finish()
    return buffer.getvalue()


def read_trajectory_mcap(data: bytes) -> dict[str, object]:
    """The messages of a trajectory MCAP by topic (decoded with mcap-ros2-support)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    reader = make_reader(io.BytesIO(data), decoder_factories=[DecoderFactory()])
    return {channel.topic: message for _, channel, _, message in reader.iter_decoded_messages()}
