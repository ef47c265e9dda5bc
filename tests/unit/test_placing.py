"""The placement gizmo's arithmetic: the yaw of its rotation and the placement it stands for."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from app.gui.placing import Placing, yaw_of

angles = st.floats(-179.0, 179.0)


@settings(max_examples=60, deadline=None)
@given(yaw=angles, tilt=st.floats(-0.3, 0.3))
def test_the_yaw_of_a_rotation_is_its_turn_about_z(yaw, tilt):
    """A pure yaw comes back exactly; a small tilt about x after it leaves the yaw (scipy's ZYX angles)."""
    turned = Rotation.from_euler("ZYX", [yaw, 0.0, np.degrees(tilt)], degrees=True)
    x, y, z, w = turned.as_quat()
    assert yaw_of((w, x, y, z)) == pytest.approx(yaw, abs=1e-9)


@settings(max_examples=60, deadline=None)
@given(
    centre=st.tuples(*[st.floats(-1.0, 1.0)] * 3),
    target=st.tuples(*[st.floats(-1.0, 1.0)] * 3),
    yaw=angles,
    point=st.tuples(*[st.floats(-1.0, 1.0)] * 3),
)
def test_the_placement_takes_the_centre_to_the_gizmo_and_turns_about_it(centre, target, yaw, point):
    placing = Placing(gui=None)
    placing.centre = np.array(centre)
    half = np.deg2rad(yaw) / 2
    placement = placing.placement_of(target, (np.cos(half), 0.0, 0.0, np.sin(half)))
    np.testing.assert_allclose(placement.points(placing.centre[None])[0], target, atol=1e-12)
    # Every other point keeps its distance and bearing from the centre, turned by the yaw.
    offset = np.asarray(point) - placing.centre
    expected = np.asarray(target) + Rotation.from_euler("z", yaw, degrees=True).apply(offset)
    np.testing.assert_allclose(placement.points(np.asarray(point)[None])[0], expected, atol=1e-12)
