"""The trajectory as ROS 2 messages in an MCAP file (readable by ROS 2 tools and Foxglove).

Two topics, one message each, CDR-encoded under the MCAP ``ros2`` profile (by numpy, a record type
per sequence element: the bytes mcap-ros2-support's encoder writes, at the speed of a copy and a few
hundred bytes a row; read back with mcap-ros2-support):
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
import struct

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


# CDR (little endian, the ROS 2 encoding) written by numpy, record by record ----------------------------
# A message is a 4-byte encapsulation header and its fields, each aligned to its size counted from the
# end of the header (a float64 on 8 bytes, an int32 on 4; an empty sequence writes its length only), as
# mcap-ros2-support's CdrWriter does. Sequences of structs (points, poses) have the same fields in every
# element, so their layout repeats every one or two elements (the start alternates between 0 and 4
# modulo 8): a numpy structured type of that period holds them, and the bytes come out in one copy.


def _layout(items: list[tuple[str, str, int]], start: int) -> tuple[dict[str, int], int]:
    """Offsets of each item from a record starting at ``start`` (past the header), and the end offset.

    Args:
        items: (name, kind, count): kind "u4", "i4", "f8" (count values each) or "raw" (count bytes).
    """
    offset, out = start, {}
    for name, kind, count in items:
        if kind == "raw":
            out[name] = offset
            offset += count
            continue
        size = 8 if kind == "f8" else 4
        if count:
            offset += -offset % size
        out[name] = offset
        offset += size * count
    return out, offset


def _records(items: list[tuple[str, str, int]], start: int, values: dict[str, np.ndarray], count: int):
    """The bytes of ``count`` records of items starting at ``start`` (past the header), and the end offset."""
    if count == 0:
        return b"", start
    _, first_end = _layout(items, start)
    _, second_end = _layout(items, first_end)
    if (first_end - start) % 8 and not (second_end - first_end) % 8:
        # The start parity changes once, then stays: the first record alone, then a period of one.
        head, offset = _single(items, start, {k: None if v is None else v[:1] for k, v in values.items()})
        body, end = _records(items, offset, {k: None if v is None else v[1:] for k, v in values.items()}, count - 1)
        return head + body, end
    layouts, offset = [], start
    for _ in range(2):  # the layout repeats with a period of 1 or 2 records
        fields, end = _layout(items, offset)
        layouts.append((offset, fields, end))
        offset = end
    period = 1 if (layouts[0][2] - layouts[0][0]) % 8 == 0 else 2
    size = layouts[period - 1][2] - layouts[0][0]
    names, formats, offsets = [], [], []
    for j in range(period):
        fields = layouts[j][1]
        for name, kind, n in items:
            if n == 0:
                continue
            names.append(f"{name}{j}")
            if kind == "raw":
                formats.append(f"V{n}")
            else:
                formats.append((f"<{kind}", (n,)) if n > 1 else f"<{kind}")
            offsets.append(fields[name] - layouts[0][0])
    group = np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": size})
    whole, tail = divmod(count, period)
    table = np.zeros(whole, dtype=group)
    for j in range(period):
        for name, kind, n in items:
            if n == 0:
                continue
            column = values[name][j : whole * period : period]
            table[f"{name}{j}"] = column if kind != "raw" else column.astype(f"V{n}")
    data = table.tobytes()
    offset = start + whole * size
    if tail:  # the last record of an odd count (period 2): one more, at the first layout's parity
        rest = {name: None if column is None else column[whole * period :] for name, column in values.items()}
        more, offset = _single(items, offset, rest)
        data += more
    return data, offset


def _single(items, start, values):
    fields, end = _layout(items, start)
    out = bytearray(end - start)
    for name, kind, n in items:
        if n == 0:
            continue
        at = fields[name] - start
        if kind == "raw":
            chunk = np.asarray(values[name][0]).astype(f"V{n}").tobytes()
        else:
            chunk = np.asarray(values[name][0], dtype=f"<{kind}").tobytes()
        out[at : at + len(chunk)] = chunk
    return bytes(out), end


def _cdr_prefix(parts: list[tuple[str, object]]) -> tuple[bytearray, int]:
    """The header (encapsulation, CDR_LE) and leading fields of a message: ("u4" | "i4", int) or ("str", text)."""
    out = bytearray(b"\x00\x01\x00\x00")
    for kind, value in parts:
        if kind == "str":
            data = str(value).encode() + b"\0"
            out += b"\0" * (-(len(out) - 4) % 4) + struct.pack("<I", len(data)) + data
        else:
            out += b"\0" * (-(len(out) - 4) % 4) + struct.pack(f"<{'I' if kind == 'u4' else 'i'}", value)
    return out, len(out) - 4


def _stamps(seconds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    nanoseconds = np.round(np.asarray(seconds, dtype=float) * 1e9).astype(np.int64)
    return (nanoseconds // 1_000_000_000).astype(np.int32), (nanoseconds % 1_000_000_000).astype(np.uint32)


def joint_trajectory_cdr(from_start: np.ndarray, q: np.ndarray, dq: np.ndarray | None, ddq: np.ndarray | None) -> bytes:
    """trajectory_msgs/msg/JointTrajectory (frame panda_link0, stamp 0, joints panda_joint1..7) as CDR."""
    k = len(from_start)
    parts = [("i4", 0), ("u4", 0), ("str", BASE_FRAME), ("u4", len(JOINT_NAMES))]
    parts += [("str", name) for name in JOINT_NAMES] + [("u4", k)]
    prefix, offset = _cdr_prefix(parts)
    nv, na = (0 if a is None else 7 for a in (dq, ddq))
    items = [
        ("np", "u4", 1), ("positions", "f8", 7), ("nv", "u4", 1), ("velocities", "f8", nv),
        ("na", "u4", 1), ("accelerations", "f8", na), ("ne", "u4", 1), ("sec", "i4", 1), ("nanosec", "u4", 1),
    ]  # fmt: skip
    sec, nanosec = _stamps(from_start)
    values = {
        "np": np.full(k, 7, np.uint32), "positions": q, "nv": np.full(k, nv, np.uint32), "velocities": dq,
        "na": np.full(k, na, np.uint32), "accelerations": ddq, "ne": np.zeros(k, np.uint32),
        "sec": sec, "nanosec": nanosec,
    }  # fmt: skip
    body, _ = _records(items, offset, values, k)
    return bytes(prefix) + body


def path_cdr(from_start: np.ndarray, position: np.ndarray, quaternion_xyzw: np.ndarray) -> bytes:
    """nav_msgs/msg/Path of tool poses (frame panda_link0, each stamped with its time from the start) as CDR."""
    k = len(from_start)
    prefix, offset = _cdr_prefix([("i4", 0), ("u4", 0), ("str", BASE_FRAME), ("u4", k)])
    frame = BASE_FRAME.encode() + b"\0"
    items = [
        ("sec", "i4", 1), ("nanosec", "u4", 1), ("frame_length", "u4", 1), ("frame", "raw", len(frame)),
        ("position", "f8", 3), ("orientation", "f8", 4),
    ]  # fmt: skip
    sec, nanosec = _stamps(from_start)
    frames = np.full(k, frame, dtype=f"S{len(frame)}")
    values = {
        "sec": sec, "nanosec": nanosec, "frame_length": np.full(k, len(frame), np.uint32), "frame": frames,
        "position": position, "orientation": quaternion_xyzw,
    }  # fmt: skip
    body, _ = _records(items, offset, values, k)
    return bytes(prefix) + body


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
        The file's bytes. The messages are encoded by numpy (a few hundred bytes a row, at the speed of
        a copy), the same bytes mcap-ros2-support's encoder writes.
    """
    from mcap.well_known import SchemaEncoding
    from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, Writer

    t = np.asarray(columns["t"], dtype=float)
    from_start = t - t[0]
    buffer = io.BytesIO()
    writer = Writer(buffer, chunk_size=1024 * 1024, compression=CompressionType.ZSTD)
    writer.start(profile="ros2", library=f"{LIBRARY_IDENTIFIER} teaching-studio")

    def write(topic: str, datatype: str, schema: str, data: bytes) -> None:
        schema_id = writer.register_schema(datatype, SchemaEncoding.ROS2, schema.encode())
        channel = writer.register_channel(topic=topic, message_encoding="cdr", schema_id=schema_id)
        writer.add_message(channel_id=channel, log_time=0, publish_time=0, sequence=0, data=data)

    if "q1" in columns:
        q = np.column_stack([columns[f"q{k}"] for k in range(1, 8)])
        data = joint_trajectory_cdr(from_start, q, joint_velocities, joint_accelerations)
        write(JOINT_TRAJECTORY_TOPIC, "trajectory_msgs/msg/JointTrajectory", JOINT_TRAJECTORY_SCHEMA, data)
    if "qw" in columns:
        quaternion = np.column_stack([columns[k] for k in ("qx", "qy", "qz", "qw")])
    else:
        quaternion = np.tile([0.0, 0.0, 0.0, 1.0], (len(t), 1))
    position = np.column_stack([columns["x"], columns["y"], columns["z"]])
    write(PATH_TOPIC, "nav_msgs/msg/Path", PATH_SCHEMA, path_cdr(from_start, position, quaternion))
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
