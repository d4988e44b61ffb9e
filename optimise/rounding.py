"""Is a solve's verdict a property of the problem, or of the machine's rounding?

The same solve on another CPU (another BLAS kernel) or with its arrays aligned otherwise differs
from this one by rounding in the last bits. A robust solve does not care; a marginal one (SLSQP
ending on the edge between converging and stalling, or between two local optima) does. To see
which a solve is without another machine, it is run again from its starts perturbed by a
relative ``SIZE`` (far below any physical meaning, a few thousand units in the last place) in
``DRAWS`` seeded draws (``Perturbation``), and the verdicts compared (``RoundingVerdict``): the
same status and, where feasible, the same cost to ``COST_AGREEMENT``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Relative size of a start's perturbation: about 5e6 units in the last place of a double, so
#: it reaches every rounding a kernel can change, and a millionth of the solver's tolerances.
SIZE = 1e-9
#: Perturbed solves per check: enough that a solve which tips one time in a few is seen.
DRAWS = 5
#: Relative cost agreement of a robust feasible solve: the solver's own tolerance on the cost is
#: far tighter, and a gait that moved to another optimum differs by far more.
COST_AGREEMENT = 1e-6


@dataclass(frozen=True)
class Perturbation:
    """Every start point of a solve multiplied, entry by entry, by 1 + size * N(0, 1), drawn
    from the generator seeded with (``seed``, the start's index)."""

    seed: int
    size: float = SIZE

    def apply(self, params: np.ndarray, index: int) -> np.ndarray:
        """(n,) ``params`` perturbed; ``index``: which start of the solve it is."""
        params = np.asarray(params, dtype=float)
        rng = np.random.default_rng((self.seed, index))
        return params * (1.0 + self.size * rng.standard_normal(params.shape))


@dataclass(frozen=True)
class RoundingVerdict:
    """A solve against its perturbed copies. statuses, costs: the base solve's first, then each
    draw's; ``agree``: every status the same and, for a feasible base, every cost within
    ``COST_AGREEMENT`` of the base's."""

    statuses: tuple[str, ...]
    costs: tuple[float, ...]

    @property
    def cost_spread(self) -> float:
        """The largest relative cost difference from the base solve."""
        base = self.costs[0]
        return max(abs(c - base) for c in self.costs) / max(abs(base), 1e-300)

    @property
    def agree(self) -> bool:
        if len(set(self.statuses)) > 1:
            return False
        return self.statuses[0] != "feasible" or self.cost_spread <= COST_AGREEMENT

    def describe(self) -> str:
        """One line: "robust" or what differed."""
        if self.agree:
            return f"robust to rounding ({len(self.costs) - 1} perturbed solves agree)"
        if len(set(self.statuses)) > 1:
            return f"marginal: statuses {', '.join(self.statuses)}"
        return f"marginal: cost differs by {self.cost_spread:.1e} (relative)"

    def to_json(self) -> dict:
        return {"draws": len(self.costs) - 1, "agree": self.agree,
                "statuses": list(self.statuses),
                "cost_spread": float(f"{self.cost_spread:.3g}")}


def rounding_verdict(base, perturbed) -> RoundingVerdict:
    """The verdict of ``base`` against ``perturbed`` (``SolveResult``s, or anything with a
    ``result`` that is one)."""
    results = [getattr(r, "result", r) for r in (base, *perturbed)]
    return RoundingVerdict(statuses=tuple(r.status.value for r in results),
                           costs=tuple(float(r.cost) for r in results))


__all__ = ["COST_AGREEMENT", "DRAWS", "Perturbation", "RoundingVerdict", "SIZE",
           "rounding_verdict"]
