"""optimize_trajectory on degenerate problems: each gives a named error or a documented result.

Settings SolverConfig.check refuses (0 or -1 iterations, a horizon of 1) were run by the Python
API: 0 and -1 iterations returned 'converged' after 13-14 fallback iterations, a horizon of 1
died in numpy ('zero-size array to reduction operation maximum').
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sa_arm.errors import InvalidCommandError
from sa_arm.expert import InfeasibleProblemError, ProblemConfig, SolverConfig, optimize_trajectory

START = np.array([0.1, 0.1])
GOAL = np.array([0.3, 0.3])
REST = np.zeros(2)


@pytest.mark.parametrize(
    ("cfg", "flag"),
    [
        (dataclasses.replace(SolverConfig(), max_iterations=0), "--solver.max-iterations"),
        (dataclasses.replace(SolverConfig(), max_iterations=-1), "--solver.max-iterations"),
        (SolverConfig(problem=ProblemConfig(horizon=1)), "--solver.problem.horizon"),
    ],
)
def test_settings_the_cli_refuses_are_refused_by_the_api(cfg: SolverConfig, flag: str) -> None:
    with pytest.raises(ValueError, match=flag):
        optimize_trajectory(START, REST, GOAL, None, cfg)


def test_a_start_at_rest_on_the_goal_stays_there() -> None:
    r = optimize_trajectory(GOAL, REST, GOAL)
    assert r.converged
    np.testing.assert_allclose(r.positions, np.broadcast_to(GOAL, r.positions.shape), atol=1e-9)
    np.testing.assert_allclose(r.commands, 0.0, atol=1e-9)


def test_a_goal_inside_an_obstacle_and_a_nan_start_are_named() -> None:
    disc = np.array([[1.0, 0.0, 0.3, 0.3, 0.03, 0.0]])  # present, disc at the goal, r = 3 cm
    with pytest.raises(InfeasibleProblemError, match="from an obstacle"):
        optimize_trajectory(START, REST, GOAL, disc)
    with pytest.raises(InvalidCommandError, match="start: contains NaN"):
        optimize_trajectory(np.array([np.nan, 0.1]), REST, GOAL)


@pytest.mark.parametrize(
    ("field", "value"), [("trajectories", True), ("trajectories", 2.5), ("per_scene", 1.5)]
)
def test_dataset_counts_that_are_no_whole_number_are_named(tmp_path, field, value) -> None:
    """trajectories=True ran 1 trajectory, 2.5 raised 'float' object cannot be interpreted as
    an integer, per_scene=1.5 'seed: expected a non-negative integer, got 1000003.0'."""
    from sa_arm.expert import ExpertDatasetConfig, generate_expert_dataset

    out = tmp_path / "x.h5"
    cfg = ExpertDatasetConfig(trajectories=4, out=str(out), backend="serial", progress=False)
    with pytest.raises(ValueError, match=rf"{field}: expected a whole number >= 1, got {value}"):
        generate_expert_dataset(dataclasses.replace(cfg, **{field: value}))
    assert not out.exists()


@pytest.mark.parametrize("shape", [(1, 5), (2, 7), (3, 4), (6,)])
def test_obstacles_not_k_by_6_are_named(shape: tuple[int, ...]) -> None:
    """The encoding is one row of 6 per obstacle. Before, any array was reshaped to (-1, 6):
    (3, 4) of ones became 2 obstacles ('goal ... is -0.3000 m from an obstacle'), (1, 5) and
    (2, 7) raised numpy's 'cannot reshape array of size 5 into shape (6)'."""
    with pytest.raises(InvalidCommandError, match=rf"obstacles: expected shape \(K, 6\).*{shape}"):
        optimize_trajectory(START, REST, GOAL, np.ones(shape))


def test_no_obstacles_in_any_empty_form_is_free_space() -> None:
    free = optimize_trajectory(START, REST, GOAL)
    for empty in (np.zeros((0, 6)), [], np.zeros((3, 6))):  # absent slots are ignored
        r = optimize_trajectory(START, REST, GOAL, empty)
        np.testing.assert_array_equal(r.positions, free.positions)
