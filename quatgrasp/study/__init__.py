"""The paper's study: best-achievable estimates per rim point, and the comparison of the optimisers."""
