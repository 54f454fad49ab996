"""What every planner result reports, declared once: :class:`Outcome` (energy, status, message, iterations,
wall time, the start that gave it, the records of every start).

:class:`~optim.result.SCPResult`, :class:`~optim.nlp.NLPResult`, :class:`~optim.globalise.GlobalResult` and
:class:`~optim.result.PlanResult` extend it with what is their own (the states and controls on their grid, the
constraint residuals in their units, the history).
"""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["Outcome", "STATUSES"]

#: the statuses a planner result can carry (``optimal``: converged with every constraint of its problem met)
STATUSES = ("optimal", "infeasible", "max_iterations", "solver_error")


@dataclass(kw_only=True)
class Outcome:
    """Outcome(energy_J=..., status=..., message="", iterations=0, wall_s=0.0, start="", starts=[])

    energy_J: the harvested energy of the plan on its own discretisation (J); status: one of :data:`STATUSES`;
    message in words; iterations: subproblems (SCP) or SLSQP iterations (NLP), summed over every start of a
    globalised plan; wall_s (s); start: the name of the start that gave the result; starts: one record per local
    run (stage, grid, start, energy, status, iterations, wall time).

    >>> Outcome(energy_J=32263.2, status="optimal").optimal
    True
    """

    energy_J: float
    status: str
    message: str = ""
    iterations: int = 0
    wall_s: float = 0.0
    start: str = ""
    starts: list = field(default_factory=list)

    @property
    def optimal(self) -> bool:
        """True when the run converged with every constraint of its own problem met."""
        return self.status == "optimal"
