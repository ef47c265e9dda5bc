"""A Franka for everyone: franka-sim (a libfranka-protocol server on MuJoCo) with the studio's Panda.

franka-sim 1.1.7 pins numpy 1.26 and MuJoCo < 3.3, which the project's own packages cannot share, so
it is installed once into a virtual environment of its own, from the package registry (nothing else
is downloaded: the robot it simulates is written here from the project's Panda):

- the MJCF is the project's MuJoCo Panda (the same URDF, armature and damping as the built-in
  simulation; contacts stay off, as there: collisions are checked on the exported samples instead,
  see app.robot.collisions);
- the URDF served to libfranka is the arm of the same description (joint names ``joint1``..``joint7``,
  which is how libfranka finds them) with libfranka's ``<position_based_velocity_limits>`` per joint:
  a deceleration limit of the joint's acceleration limit (FCI "Limits for Panda") and no offset, so
  the velocity limit falls to zero exactly at the joint's position limit, as the Panda's does.

The server listens on 127.0.0.1 only, and enforces the FCI's motion limits (a command that breaks
one aborts the motion with the reflex libfranka names, as on the real robot). libfranka uses fixed
ports (TCP 1337 and UDP), so one simulated robot runs on a machine at a time.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

from app.errors import TeachingError
from app.robot.limits import PANDA_LIMITS
from app.robot.model import JOINT_ARMATURE, JOINTS, PandaModel

__all__ = [
    "FRANKA_SIM_VERSION",
    "LIBFRANKA_PORT",
    "RobotSim",
    "RobotSimError",
    "franka_sim_python",
    "libfranka_port_free",
    "panda_mjcf",
    "panda_urdf_for_libfranka",
    "write_robot_files",
]

FRANKA_SIM_VERSION = "1.1.7"
LIBFRANKA_PORT = 1337  # libfranka's command port (fixed by the protocol)
_ARM_LINKS = tuple(f"panda_link{k}" for k in range(9))
# franka-sim 1.1.7's position servo damping (mujoco_franka_sim.ARM_POSITION_KD) [N m s/rad]
FRANKA_SIM_SERVO_DAMPING = (450.0, 450.0, 350.0, 350.0, 200.0, 200.0, 200.0)
SERVO_ARMATURE_MARGIN = 1.5  # armature >= this x k_d dt keeps the explicit servo stable (k_d dt / I <= 2/3)


class RobotSimError(TeachingError):
    """franka-sim could not be installed or started."""


def franka_sim_home() -> Path:
    """Where franka-sim's own environment lives: $FRANKA_SIM_HOME, else the user's cache."""
    explicit = os.environ.get("FRANKA_SIM_HOME")
    if explicit:
        return Path(explicit)
    cache = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return cache / "emg-teaching-studio" / f"franka-sim-{FRANKA_SIM_VERSION}"


def franka_sim_python(install: bool = True, log=print) -> Path:
    """The Python of franka-sim's environment, made (once, from the registry) when ``install``."""
    home = franka_sim_home()
    python = home / "bin" / "python"
    if (home / "installed").is_file():
        return python
    if not install:
        raise RobotSimError(f"franka-sim is not installed in {home}; run `python -m app robot-sim` once")
    log(f"installing franka-sim {FRANKA_SIM_VERSION} into {home} (once; it needs its own numpy and MuJoCo)")
    home.parent.mkdir(parents=True, exist_ok=True)
    steps = (
        [sys.executable, "-m", "venv", str(home)],
        [str(python), "-m", "pip", "install", "--quiet", f"franka-sim=={FRANKA_SIM_VERSION}"],
    )
    for step in steps:
        done = subprocess.run(step, capture_output=True, text=True)
        if done.returncode != 0:
            raise RobotSimError(f"installing franka-sim failed ({' '.join(step[:4])}):\n{done.stderr[-2000:]}")
    (home / "installed").write_text(FRANKA_SIM_VERSION + "\n")
    return python


def panda_mjcf(model: PandaModel) -> str:
    """The project's MuJoCo Panda as MJCF text, for franka-sim's physics (contacts off, as in the studio).

    franka-sim servos the commanded positions with explicit PD torques of the FR3's gains (damping
    up to 450 N m s/rad) at 1 kHz. With the Panda's 0.1 kg m^2 of armature that servo is unstable
    where joints 1 and 3 align (q2 near 0: their opposite motion has about 0.2 kg m^2 and
    k_d dt / I > 2): a limit cycle of +-16 mrad, measured. Each joint therefore carries at least
    SERVO_ARMATURE_MARGIN x k_d dt of armature in the simulated robot (0.68 kg m^2 for joints 1-2).
    """
    spec = model.mujoco_spec()
    for joint in spec.joints:
        if joint.name in JOINTS:
            k = JOINTS.index(joint.name)
            joint.armature = max(JOINT_ARMATURE, SERVO_ARMATURE_MARGIN * FRANKA_SIM_SERVO_DAMPING[k] * 1e-3)
    return spec.to_xml()


def panda_urdf_for_libfranka(model: PandaModel) -> str:
    """The Panda's arm as libfranka reads it: links 0-8, joints joint1..joint7 with their limit elements."""
    root = ET.fromstring(model.urdf)
    for joint in list(root.findall("joint")):
        child = joint.find("child").get("link")
        if child not in _ARM_LINKS:
            root.remove(joint)  # the hand and its fingers: libfranka models the arm to the flange
            continue
        name = joint.get("name")
        if name in JOINTS:
            k = JOINTS.index(name)
            element = ET.SubElement(joint, "position_based_velocity_limits")
            element.set("deceleration_limit", repr(float(PANDA_LIMITS.ddq_max[k])))
            element.set("velocity_offset", "0.0")
    for link in list(root.findall("link")):
        if link.get("name") not in _ARM_LINKS:
            root.remove(link)
    text = ET.tostring(root, encoding="unicode")
    return text.replace('"panda_joint', '"joint').replace('"panda_link', '"link')


def write_robot_files(folder: Path, model: PandaModel | None = None) -> tuple[Path, Path]:
    """Write the MJCF and the libfranka URDF of the studio's Panda into folder; return their paths."""
    model = model or PandaModel()
    folder.mkdir(parents=True, exist_ok=True)
    mjcf, urdf = folder / "panda.xml", folder / "panda_libfranka.urdf"
    mjcf.write_text(panda_mjcf(model))
    urdf.write_text(panda_urdf_for_libfranka(model))
    return mjcf, urdf


def libfranka_port_free(host: str = "127.0.0.1") -> bool:
    """Whether libfranka's TCP port is free here (one simulated robot per machine)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            probe.bind((host, LIBFRANKA_PORT))
        except OSError:
            return False
    return True


@dataclass
class RobotSim:
    """A running franka-sim with the studio's Panda, on one address of this machine.

    Use as a context manager, or call start() and stop(). ``output`` keeps the server's lines
    (motion-limit violations and reflexes are logged there).
    """

    folder: Path
    host: str = "127.0.0.1"
    enforce_limits: bool = True
    output: list[str] = field(default_factory=list)
    _process: subprocess.Popen | None = None

    def start(self, timeout: float = 60.0, log=print) -> RobotSim:
        if not libfranka_port_free(self.host):
            raise RobotSimError(
                f"port {LIBFRANKA_PORT} on {self.host} is taken (another robot server runs here?): libfranka "
                "uses fixed ports, so one simulated robot runs on a machine at a time"
            )
        python = franka_sim_python(log=log)
        mjcf, urdf = write_robot_files(Path(self.folder))
        command = [str(python), str(Path(__file__).with_name("sim_launch.py")), "--mjcf", str(mjcf)]
        command += ["--urdf", str(urdf), "--host", self.host] + ([] if self.enforce_limits else ["--no-enforce"])
        env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}  # its own packages
        self._process = subprocess.Popen(
            command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True, env=env
        )
        threading.Thread(target=self._drain, daemon=True).start()
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self._process.poll() is not None:
                raise RobotSimError(f"franka-sim stopped at start:\n{''.join(self.output[-20:])}")
            if not libfranka_port_free(self.host):
                return self
            time.sleep(0.1)
        self.stop()
        raise RobotSimError(f"franka-sim did not listen within {timeout:g} s:\n{''.join(self.output[-20:])}")

    def _drain(self) -> None:
        for line in self._process.stdout:
            self.output.append(line)
            del self.output[:-2000]

    def stop(self) -> None:
        if not self.running:
            return
        self._process.send_signal(signal.SIGINT)
        try:
            self._process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self._process.kill()
            self._process.wait()

    @property
    def running(self) -> bool:
        return self._process is not None and self._process.poll() is None

    def __enter__(self) -> RobotSim:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()
