import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from sa_arm.policy.blend import (
    geometric_blend,
    geometric_blend_torch,
    linear_blend,
    linear_blend_torch,
)
from sa_arm.policy.hindsight import hindsight_alpha


def unit(deg, speed=1.0):
    r = np.radians(deg)
    return speed * np.array([np.cos(r), np.sin(r)])


def test_linear_blend_eq1():
    a_u, a_r = np.array([1.0, 0.0]), np.array([0.0, 2.0])
    np.testing.assert_allclose(linear_blend(a_u, a_r, 0.0), a_u)
    np.testing.assert_allclose(linear_blend(a_u, a_r, 1.0), a_r)
    np.testing.assert_allclose(linear_blend(a_u, a_r, 0.25), [0.75, 0.5])


def test_geometric_blend_eq2_keeps_speed_and_rotates_by_alpha_theta():
    a_u, a_r = unit(10, 0.2), unit(70, 3.0)
    out = geometric_blend(a_u, a_r, 0.5)
    np.testing.assert_allclose(out, unit(40, 0.2), atol=1e-15)
    np.testing.assert_allclose(geometric_blend(a_u, a_r, 1.0), unit(70, 0.2), atol=1e-15)
    # Clockwise case: from 10 deg to -50 deg.
    np.testing.assert_allclose(geometric_blend(a_u, unit(-50), 0.25), unit(-5, 0.2), atol=1e-15)


@pytest.mark.parametrize(
    ("h_deg", "expected"),
    [
        *[(30, 1 / 3), (45, 0.5), (0, 0.0), (90, 1.0), (-20, 0.0), (120, 1.0), (-100, 0.0)],
        *[(200, 1.0), (91, 1.0), (100, 1.0), (-1, 0.0)],  # 91, 100, -1: just outside the cone
    ],
)
def test_hindsight_alpha_eq3_worked_cases(h_deg, expected):
    # a_u along x, a_r along y: the cone is [0, 90] deg.
    alpha, valid = hindsight_alpha(unit(0), unit(90), unit(h_deg))
    assert valid
    assert alpha == pytest.approx(expected, abs=1e-12)


def test_hindsight_alpha_clockwise_cone():
    alpha, valid = hindsight_alpha(unit(0), unit(-60), unit(-15))
    assert valid and alpha == pytest.approx(0.25)


def test_hindsight_alpha_degenerate_inputs_are_masked():
    _, valid = hindsight_alpha(np.zeros(2), unit(90), unit(30))
    assert not valid
    _, valid = hindsight_alpha(unit(0), np.zeros(2), unit(30))
    assert not valid
    _, valid = hindsight_alpha(unit(0), unit(0.2), unit(30))  # a_u parallel to a_r
    assert not valid
    _, valid = hindsight_alpha(unit(0), unit(90), np.zeros(2))
    assert not valid


@settings(max_examples=200, deadline=None)
@given(st.floats(-179, 179), st.floats(-179, 179), st.floats(0, 1), st.floats(0.01, 0.35))
def test_blending_with_hindsight_alpha_points_along_a_h(u_deg, ur_deg, frac, speed):
    # Put a_h inside the cone: geometric blending with the hindsight alpha must point along a_h.
    if abs(ur_deg) < 2:
        return
    a_u, a_r = unit(u_deg, speed), unit(u_deg + ur_deg, 0.3)
    a_h = unit(u_deg + frac * ur_deg, 0.1)
    alpha, valid = hindsight_alpha(a_u, a_r, a_h)
    assert valid
    a_s = geometric_blend(a_u, a_r, alpha)
    np.testing.assert_allclose(a_s / np.linalg.norm(a_s), a_h / np.linalg.norm(a_h), atol=1e-9)
    assert np.linalg.norm(a_s) == pytest.approx(speed)


def test_torch_twins_match_and_are_differentiable():
    rng = np.random.default_rng(0)
    a_u, a_r, al = rng.normal(size=(64, 2)), rng.normal(size=(64, 2)), rng.random(64)
    tu, tr = torch.tensor(a_u, requires_grad=True), torch.tensor(a_r, requires_grad=True)
    ta = torch.tensor(al, requires_grad=True)
    out = geometric_blend_torch(tu, tr, ta)
    np.testing.assert_allclose(out.detach().numpy(), geometric_blend(a_u, a_r, al), atol=1e-12)
    out.sum().backward()
    assert torch.isfinite(ta.grad).all() and torch.isfinite(tu.grad).all()
    np.testing.assert_allclose(
        linear_blend_torch(tu, tr, ta).detach().numpy(), linear_blend(a_u, a_r, al), atol=1e-12
    )
    # Zero vectors: finite gradient, a_s = a_u (= 0).
    z = torch.zeros(3, 2, dtype=torch.float64, requires_grad=True)
    a = torch.full((3,), 0.5, dtype=torch.float64, requires_grad=True)
    out = geometric_blend_torch(z, z, a)
    out.sum().backward()
    assert torch.isfinite(z.grad).all() and torch.isfinite(a.grad).all()
    assert torch.equal(out, torch.zeros(3, 2, dtype=torch.float64))


def test_torch_geometric_blend_with_a_zero_robot_command_is_the_person_command():
    """A zero ``a_r`` has no direction: the angle is masked to 0 with a zero gradient where
    both |cross| and |dot| are below 1e-12 (the ``angle_ur_torch`` docstring), so Eq. 2 leaves a
    non-zero ``a_u`` exactly as it is for every alpha, d a_s / d alpha = 0, d a_s / d a_u = I
    and d a_s / d a_r = 0. The last row's a_r = (0, 1e-14) is vanishingly small (cross 1e-15,
    dot 0): masked too, though its exact angle would be 90 deg."""
    u = torch.tensor([[0.1, 0.0], [-0.03, 0.2], [0.0, -0.35], [0.1, 0.0]], dtype=torch.float64)
    tu = u.clone().requires_grad_(True)
    r = torch.zeros(4, 2, dtype=torch.float64)
    r[3, 1] = 1e-14
    tr = r.clone().requires_grad_(True)
    ta = torch.tensor([0.0, 0.5, 1.0, 1.0], dtype=torch.float64, requires_grad=True)
    out = geometric_blend_torch(tu, tr, ta)
    assert torch.equal(out, u)
    out[:, 0].sum().backward()  # d a_s,x / d (a_u, a_r, alpha)
    assert torch.equal(ta.grad, torch.zeros(4, dtype=torch.float64))
    assert torch.equal(tr.grad, torch.zeros(4, 2, dtype=torch.float64))
    assert torch.equal(tu.grad, torch.tensor([[1.0, 0.0]] * 4, dtype=torch.float64))


def test_numpy_geometric_blend_masks_vanishingly_small_commands_like_torch():
    """The numpy twin follows the same rule: a_r = (0, 1e-13) against a_u = (0.3, 0) has
    cross 3e-14 and dot 0, both below 1e-12, so a_u is left as it is at alpha 1 (before, numpy
    turned it by the exact 90 deg while torch did not)."""
    u = np.array([[0.3, 0.0], [0.3, 0.0]])
    r = np.array([[0.0, 1e-13], [0.0, 1e-5]])  # the second: cross 3e-6, a real direction
    a = np.ones(2)
    out = geometric_blend(u, r, a)
    np.testing.assert_array_equal(out[0], u[0])
    np.testing.assert_allclose(out[1], [0.0, 0.3], atol=1e-15)
    twin = geometric_blend_torch(torch.tensor(u), torch.tensor(r), torch.tensor(a)).numpy()
    np.testing.assert_allclose(out, twin, atol=1e-15)


def test_linear_hindsight_alpha_is_the_least_squares_blend():
    from sa_arm.policy.hindsight import hindsight_alpha_linear

    a_u, a_r = np.array([1.0, 0.0]), np.array([0.0, 1.0])
    for a_h, expected in (
        ([0.5, 0.5], 0.5),
        ([0.0, 1.0], 1.0),
        ([1.0, 0.0], 0.0),
        ([-1.0, 2.0], 1.0),
        ([0.9, 0.3], 0.2),
    ):
        alpha, valid = hindsight_alpha_linear(a_u, a_r, np.array(a_h))
        assert valid and alpha == pytest.approx(expected)
    _, valid = hindsight_alpha_linear(a_u, a_u, np.array([0.0, 1.0]))
    assert not valid


def test_linear_hindsight_alpha_clips_below_0_and_masks_a_zero_a_h():
    """The least-squares alpha ``((a_h - a_u) . (a_r - a_u)) / |a_r - a_u|^2`` is clipped to
    [0, 1] at the lower end too, and a zero ``a_h`` is masked (the docstring): for
    a_u = (1, 0), a_r = (0, 1), a_h = (2, -1) the raw value is ((1, -1) . (-1, 1)) / 2 = -1."""
    from sa_arm.policy.hindsight import hindsight_alpha_linear

    a_u, a_r = np.array([1.0, 0.0]), np.array([0.0, 1.0])
    alpha, valid = hindsight_alpha_linear(a_u, a_r, np.array([2.0, -1.0]))
    assert valid and alpha == 0.0
    alpha, valid = hindsight_alpha_linear(a_u, a_r, np.zeros(2))
    assert not valid and alpha == 0.0


def test_hindsight_alpha_undefined_below_1_degree_between_a_u_and_a_r():
    """Eq. 3 is masked where ``|theta_ur| < MIN_ANGLE`` = 1 deg and defined above it: at
    0.9 deg no target; at 1.1 deg with a_h halfway, alpha = 0.55 / 1.1 = 0.5."""
    _, valid = hindsight_alpha(unit(0), unit(0.9), unit(0.45))
    assert not valid
    alpha, valid = hindsight_alpha(unit(0), unit(1.1), unit(0.55))
    assert valid and alpha == pytest.approx(0.5, abs=1e-9)


@pytest.mark.parametrize("blend", [linear_blend, geometric_blend])
def test_blends_refuse_an_alpha_outside_0_1_or_a_command_that_is_not_2d(blend):
    from sa_arm.errors import InvalidCommandError

    a_u, a_r = unit(0), unit(90)
    for bad in (1.7, -0.1, np.nan, np.array([0.5, np.nan])):
        with pytest.raises(InvalidCommandError, match="alpha"):
            blend(np.stack([a_u, a_u]), np.stack([a_r, a_r]), bad)
    with pytest.raises(InvalidCommandError, match=r"a_r: expected shape \(\.\.\., 2\)"):
        blend(a_u, np.ones(3), 0.5)
    with pytest.raises(InvalidCommandError, match="a_u"):
        blend(np.float64(1.0), a_r, 0.5)
    np.testing.assert_allclose(blend(a_u, a_r, 0.0), a_u, atol=1e-15)  # the bounds are allowed


@pytest.mark.parametrize("blend", [linear_blend, geometric_blend])
def test_blends_refuse_non_finite_commands_and_batches_that_do_not_broadcast(blend):
    """inf in a command gave inf (linear) or NaN (geometric); mismatched batches a numpy error."""
    from sa_arm.errors import InvalidCommandError

    with pytest.raises(InvalidCommandError, match=r"a_u: contains NaN or inf"):
        blend([np.inf, 0.0], [0.1, 0.0], 0.5)
    with pytest.raises(InvalidCommandError, match=r"a_r: contains NaN or inf"):
        blend([0.1, 0.0], [np.nan, 0.0], 0.5)
    with pytest.raises(InvalidCommandError, match=r"a_u \(3, 2\), a_r \(2, 2\) .* broadcast"):
        blend(np.ones((3, 2)), np.ones((2, 2)), 0.5)


def test_hindsight_alpha_refuses_commands_that_are_not_planar():
    """A (3,) command silently gave (0, False); a scalar an IndexError."""
    from sa_arm.errors import InvalidCommandError
    from sa_arm.policy.hindsight import hindsight_alpha_linear

    for fn in (hindsight_alpha, hindsight_alpha_linear):
        with pytest.raises(InvalidCommandError, match=r"a_u: expected shape .*, got \(3,\)"):
            fn([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0])
        with pytest.raises(InvalidCommandError, match=r"a_h: expected shape .*, got \(\)"):
            fn([1.0, 0.0], [0.0, 1.0], 3.0)
        with pytest.raises(InvalidCommandError, match=r"do not broadcast"):
            fn(np.ones((3, 2)), np.ones((2, 2)), np.ones((3, 2)))
