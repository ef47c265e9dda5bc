"""Write the SYNTHETIC sample recordings of recordings/ reproducibly.

    python recordings/make_samples.py

- obstacle_course_synthetic.csv, tilted_welding_synthetic.csv: demonstrations of the paper's two
  tasks by a simulated hand (overlapping minimum-jerk strokes, 8-12 Hz tremor, involuntary
  jerks), with the stiffness that the task's accuracy zones ask for.
- *_semg.csv: 8-channel, 1 kHz synthetic forearm sEMG whose co-contraction follows that stiffness
  (band-limited noise, 50 Hz hum, baseline wander, motion artefacts), on the same clock.
- *_semg_truth.csv: the stiffness profile (t, sigma) that generated the sEMG.
- mvc_calibration_synthetic_semg.csv (+ _truth.json): a calibration with three maximum contractions.
"""

import json
from pathlib import Path

import numpy as np

from app.semg import calibration_recording, semg_for_stiffness
from app.splines import Demonstration
from app.store import atomic_write_text, demonstration_csv, semg_csv, trajectory_csv
from app.synthetic import obstacle_course, tilted_welding

HERE = Path(__file__).resolve().parent
SEMG_RATE = 1000.0


def _write_semg(name: str, t_demo: np.ndarray, stiffness: np.ndarray, seed: int) -> None:
    t = np.arange(t_demo[0], t_demo[-1] + 0.5 / SEMG_RATE, 1.0 / SEMG_RATE)
    sigma = np.interp(t, t_demo, stiffness)
    recording = semg_for_stiffness(t, sigma, seed=seed)
    atomic_write_text(HERE / f"{name}_semg.csv", semg_csv(t, recording.signal))
    atomic_write_text(HERE / f"{name}_semg_truth.csv", trajectory_csv({"t": t[::10], "sigma": sigma[::10]}))


def main() -> None:
    course = obstacle_course(n_samples=6000, duration=60.0, seed=0)
    demo = Demonstration(course.t, course.position, stiffness=course.stiffness)
    atomic_write_text(HERE / "obstacle_course_synthetic.csv", demonstration_csv(demo))
    _write_semg("obstacle_course_synthetic", course.t, course.stiffness, seed=10)

    tilt = tilted_welding(n_samples=3000, duration=30.0, seed=1)
    demo = Demonstration(tilt.t, tilt.position, tilt.quaternion, tilt.stiffness)
    atomic_write_text(HERE / "tilted_welding_synthetic.csv", demonstration_csv(demo))
    _write_semg("tilted_welding_synthetic", tilt.t, tilt.stiffness, seed=11)

    calibration = calibration_recording(seed=12)
    atomic_write_text(HERE / "mvc_calibration_synthetic_semg.csv", semg_csv(calibration.t, calibration.signal))
    truth = {"synthetic": True, "contractions": calibration.contractions, "rate_hz": SEMG_RATE}
    atomic_write_text(HERE / "mvc_calibration_synthetic_truth.json", json.dumps(truth, indent=2) + "\n")


if __name__ == "__main__":
    main()
