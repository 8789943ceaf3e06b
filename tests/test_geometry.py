import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from sa_arm.geometry import rotate, scene_sdf, signed_angle, time_of_impact

DISC = np.array([[1, 0, 0.0, 0.0, 1.0, 1.0]])
BOX = np.array([[1, 1, 0.0, 0.0, 1.0, 0.5]])


def test_signed_angle_and_rotation():
    assert np.isclose(signed_angle(np.array([1.0, 0]), np.array([0, 1.0])), np.pi / 2)
    assert np.isclose(signed_angle(np.array([1.0, 0]), np.array([0, -1.0])), -np.pi / 2)
    np.testing.assert_allclose(rotate(np.array([1.0, 0]), np.pi / 2), [0, 1], atol=1e-15)


def test_sdf_exact_values():
    assert np.isclose(scene_sdf(np.array([3.0, 0]), DISC), 2.0)
    assert np.isclose(scene_sdf(np.array([0.0, 0]), DISC), -1.0)
    assert np.isclose(scene_sdf(np.array([2.0, 1.5]), BOX), np.sqrt(2.0))
    assert np.isclose(scene_sdf(np.array([0.0, 0.25]), BOX), -0.25)


def test_time_of_impact_exact():
    # Moving right from x=-3 by 4: hits the unit disc at x=-1, t=0.5; the box at x=-1 too.
    p, d = np.array([-3.0, 0.0]), np.array([4.0, 0.0])
    assert np.isclose(time_of_impact(p, d, DISC)[0], 0.5)
    assert np.isclose(time_of_impact(p, d, BOX)[0], 0.5)
    # Missing above.
    assert np.isinf(time_of_impact(np.array([-3.0, 1.5]), d, DISC)[0])
    # Starting on the surface and leaving: no contact.
    assert np.isinf(time_of_impact(np.array([-1.0, 0.0]), np.array([-1.0, 0.0]), DISC)[0])


@settings(max_examples=200, deadline=None)
@given(st.floats(-3, 3), st.floats(-3, 3), st.floats(-8, 8), st.floats(-8, 8), st.booleans())
def test_segment_hits_iff_it_passes_inside(px, py, dx, dy, box):
    obs = BOX if box else DISC
    p = np.array([px, py])
    if scene_sdf(p, obs) <= 1e-9:
        return
    d = np.array([dx, dy])
    s = np.linspace(0, 1, 2001)[:, None]
    inside = scene_sdf(p + s * d, obs) < -1e-6
    t = time_of_impact(p, d, obs)[0]
    if inside.any():
        assert t <= s[np.argmax(inside), 0] + 1e-9
    if np.isfinite(t):
        assert scene_sdf(p + t * d, obs) <= 1e-6


def test_hypothesis_writes_nothing_into_the_checkout() -> None:
    """Its storage (constants, unicode data) is the conftest's temporary folder."""
    from pathlib import Path

    from hypothesis.configuration import storage_directory

    home = storage_directory("x", intent_to_write=False).home_directory.resolve()
    root = Path(__file__).resolve().parents[1]
    assert root not in home.parents and home != root / ".hypothesis"
