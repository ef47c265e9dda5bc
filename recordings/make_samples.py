"""Write the synthetic sample demonstrations of recordings/ reproducibly.

    python recordings/make_samples.py

The demonstrations are SYNTHETIC: a simulated hand (minimum-jerk strokes, 8-12 Hz tremor,
involuntary jerks) follows the paper's tasks; the stiffness follows the task's accuracy zones.
"""

from pathlib import Path

from app.splines import Demonstration
from app.store import atomic_write_text, demonstration_csv
from app.synthetic import obstacle_course, tilted_welding

HERE = Path(__file__).resolve().parent

if __name__ == "__main__":
    course = obstacle_course(n_samples=6000, duration=60.0, seed=0)
    atomic_write_text(
        HERE / "obstacle_course_synthetic.csv",
        demonstration_csv(Demonstration(course.t, course.position, stiffness=course.stiffness)),
    )
    tilt = tilted_welding(n_samples=3000, duration=30.0, seed=1)
    atomic_write_text(
        HERE / "tilted_welding_synthetic.csv",
        demonstration_csv(Demonstration(tilt.t, tilt.position, tilt.quaternion, tilt.stiffness)),
    )
