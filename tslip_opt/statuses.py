"""How a solve ends. A ``str`` enum: its values are the strings written to ``solution.json`` and
the sweep summaries, and a status read back from a file compares equal to its member."""
from enum import Enum


class Status(str, Enum):
    """A solve's status: ``SUCCESS`` only for a converged NLP whose certificate passed."""

    UNVERIFIED = "unverified"  # solved, not yet certified
    SUCCESS = "success"
    NOT_CERTIFIED = "not_certified"  # converged, but the re-simulation certificate failed
    NOT_CONVERGED = "not_converged"
    TIMEOUT = "timeout"  # the wall-time limit solver.max_wall_time_s was reached
    INVALID_EVALUATION = "invalid_evaluation"  # the model evaluated to NaN or inf
    # a sweep case not solved: inferred to have no gait from its grid neighbours and its own
    # cheap verdicts (``sweep_skips``); not a failure of a solve, not a certified gait
    SKIPPED = "skipped (inferred)"

    def __str__(self) -> str:
        return self.value
