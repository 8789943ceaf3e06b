"""The expert: a Gauss-Newton trajectory optimizer and the datasets the motion network imitates."""

from sa_arm.expert.dataset import (
    ExpertDataset,
    ExpertDatasetConfig,
    generate_expert_dataset,
    load_expert_dataset,
)
from sa_arm.expert.optimizer import (
    InfeasibleProblemError,
    SolverConfig,
    TrajectoryResult,
    Violation,
    optimize_trajectory,
)
from sa_arm.expert.problem import ProblemConfig

__all__ = [
    "ExpertDataset",
    "ExpertDatasetConfig",
    "InfeasibleProblemError",
    "ProblemConfig",
    "SolverConfig",
    "TrajectoryResult",
    "Violation",
    "generate_expert_dataset",
    "load_expert_dataset",
    "optimize_trajectory",
]
