"""DIRECT (scipy.optimize.direct, locally biased) on the chart box, negated to maximise.

scipy's `maxfun` is only checked between iterations, so the budget is enforced here: the wrapped objective
stops the search when the budget is spent. Repeated rotations (chart poles, antipodes) are answered from
the history and do not count.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import direct

from quatgrasp.geometry.cells import root_cell
from quatgrasp.geometry.s3 import from_hyperspherical
from quatgrasp.optim.objective import BudgetExhausted, Objective


def run_direct(objective: Objective, domain: str = "so3", locally_biased: bool = True) -> None:
    """Minimise -f over the domain's (phi, psi, theta) box until the budget is spent or DIRECT converges."""
    box = root_cell(domain)

    def negated(angles: np.ndarray) -> float:
        value, _ = objective(from_hyperspherical(angles))
        return -value

    budget = objective.budget
    try:
        direct(negated, list(zip(box.lower, box.upper)), maxfun=20 * budget + 100, maxiter=100 * budget,
               locally_biased=locally_biased, vol_tol=0.0, len_tol=1e-12)
    except BudgetExhausted:
        pass
