"""Write the SYNTHETIC sample recordings of recordings/ reproducibly.

    python recordings/make_samples.py

- obstacle_course_synthetic.csv, tilted_welding_synthetic.csv: demonstrations of the paper's two
  tasks, recorded at 100 Hz from the simulated Panda while a simulated hand (overlapping
  minimum-jerk strokes, 8-12 Hz tremor, involuntary jerks) drags it through the teaching
  controller (app.robot.scripted), with the stiffness that the task's accuracy zones ask for.
- *_semg.csv: 8-channel, 1 kHz synthetic forearm sEMG whose co-contraction follows that stiffness
  (band-limited noise, 50 Hz hum, baseline wander, motion artefacts), on the same clock.
- *_semg_truth.csv: the stiffness profile (t, sigma) that generated the sEMG.
- mvc_calibration_synthetic_semg.csv (+ _truth.json): a calibration with three maximum contractions.

`python bench/sample_figures.py` prints how much the tolerance tube shapes the optimized splines of
the demonstrations at the default settings (see README.md here).
"""

import json
from pathlib import Path

import numpy as np

from app.io import atomic_write_text, demonstration_csv, semg_csv, trajectory_csv
from app.robot import PandaModel, scripted_teaching
from app.semg import calibration_recording, semg_for_stiffness

HERE = Path(__file__).resolve().parent
SEMG_RATE = 1000.0


def _write_semg(name: str, t_demo: np.ndarray, stiffness: np.ndarray, seed: int) -> None:
    t = np.arange(t_demo[0], t_demo[-1] + 0.5 / SEMG_RATE, 1.0 / SEMG_RATE)
    sigma = np.interp(t, t_demo, stiffness)
    recording = semg_for_stiffness(t, sigma, seed=seed)
    atomic_write_text(HERE / f"{name}_semg.csv", semg_csv(t, recording.signal))
    atomic_write_text(HERE / f"{name}_semg_truth.csv", trajectory_csv({"t": t[::10], "sigma": sigma[::10]}))


def main() -> None:
    model = PandaModel()
    course = scripted_teaching("obstacle-course", duration=60.0, seed=0, model=model).demonstration
    atomic_write_text(HERE / "obstacle_course_synthetic.csv", demonstration_csv(course))
    _write_semg("obstacle_course_synthetic", course.t, course.stiffness, seed=10)

    tilt = scripted_teaching("tilted-welding", duration=30.0, seed=1, model=model).demonstration
    atomic_write_text(HERE / "tilted_welding_synthetic.csv", demonstration_csv(tilt))
    _write_semg("tilted_welding_synthetic", tilt.t, tilt.stiffness, seed=11)

    calibration = calibration_recording(seed=12)
    atomic_write_text(HERE / "mvc_calibration_synthetic_semg.csv", semg_csv(calibration.t, calibration.signal))
    truth = {"synthetic": True, "contractions": calibration.contractions, "rate_hz": SEMG_RATE}
    atomic_write_text(HERE / "mvc_calibration_synthetic_truth.json", json.dumps(truth, indent=2) + "\n")


if __name__ == "__main__":
    main()
