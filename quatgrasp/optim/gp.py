"""A noise-free Gaussian process with incremental Cholesky updates, on quaternions or chart angles.

Kernels (unit signal variance; the GP works on standardised values with zero mean):
- `quaternion`: k(q, q') = exp(kappa ((q . q')^2 - 1)). Equal for q and -q, a Gaussian kernel on rotation
  matrices (strictly positive definite on SO(3)); like a squared exponential in rotation angle with
  length^2 = 2 / kappa for small angles. Points are canonicalised before they enter.
- `chart`: squared exponential on (phi, psi, theta) with the same length sqrt(2 / kappa), as in the paper;
  it ignores that phi wraps, the poles and the antipodes.
Adding a point costs O(t^2) (one triangular solve and one new Cholesky row), not O(t^3).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import solve_triangular

from quatgrasp.errors import InputError
from quatgrasp.geometry.s3 import canonicalize, to_hyperspherical

KERNELS = ("quaternion", "chart")


class GaussianProcess:
    """GP regression on at most `capacity` points; `add` one observation, `predict` many at once."""

    def __init__(self, kernel: str = "quaternion", kappa: float = 10.0, jitter: float = 1e-9,
                 capacity: int = 300) -> None:
        if kernel not in KERNELS:
            raise InputError(f"kernel: unknown kernel '{kernel}' (expected one of {', '.join(KERNELS)})")
        if not kappa > 0:
            raise InputError(f"kappa: must be positive, got {kappa}")
        if not 0 < jitter < 1:
            raise InputError(f"jitter: must be in (0, 1), got {jitter}")
        self.kernel = kernel
        self.kappa = float(kappa)
        self.jitter = float(jitter)
        dim = 4 if kernel == "quaternion" else 3
        self._points = np.empty((capacity, dim))
        self._values = np.empty(capacity)
        self._cholesky = np.zeros((capacity, capacity))
        self._alpha = np.empty(0)
        self._mean, self._scale = 0.0, 1.0
        self.size = 0

    def features(self, quaternions: np.ndarray) -> np.ndarray:
        """The kernel's input for chart quaternions (m, 4): canonical quaternions or chart angles."""
        if self.kernel == "quaternion":
            return canonicalize(quaternions)
        return to_hyperspherical(quaternions)

    def _covariance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        if self.kernel == "quaternion":
            return np.exp(self.kappa * (np.square(a @ b.T) - 1.0))
        squared = np.sum(a * a, 1)[:, None] + np.sum(b * b, 1)[None, :] - 2.0 * a @ b.T
        return np.exp(-0.25 * self.kappa * np.maximum(squared, 0.0))

    def add(self, quaternion: np.ndarray, value: float) -> None:
        """Condition on f(quaternion) = value: one new Cholesky row, then re-standardise the values."""
        x = self.features(np.asarray(quaternion, dtype=float)[None, :])
        t = self.size
        if t == self._values.size:
            raise RuntimeError("GaussianProcess is full: raise its capacity")
        L = self._cholesky
        if t:
            cross = self._covariance(self._points[:t], x)[:, 0]
            row = solve_triangular(L[:t, :t], cross, lower=True, check_finite=False)
            pivot = 1.0 + self.jitter - row @ row
            L[t, :t] = row
        else:
            pivot = 1.0 + self.jitter
        L[t, t] = np.sqrt(max(pivot, self.jitter))
        self._points[t] = x[0]
        self._values[t] = value
        self.size = t + 1
        values = self._values[: self.size]
        self._mean = float(values.mean())
        spread = float(values.std())
        self._scale = spread if spread > 0 else 1.0
        standardised = (values - self._mean) / self._scale
        Lt = L[: self.size, : self.size]
        half = solve_triangular(Lt, standardised, lower=True, check_finite=False)
        self._alpha = solve_triangular(Lt.T, half, lower=False, check_finite=False)

    def predict(self, quaternions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Posterior mean and standard deviation (in f's units) at chart quaternions (m, 4)."""
        x = self.features(np.asarray(quaternions, dtype=float))
        if self.size == 0:
            return np.full(len(x), self._mean), np.full(len(x), self._scale)
        t = self.size
        cross = self._covariance(self._points[:t], x)
        mean = cross.T @ self._alpha
        reduced = solve_triangular(self._cholesky[:t, :t], cross, lower=True, check_finite=False)
        variance = np.maximum(1.0 - np.sum(reduced * reduced, axis=0), 0.0)
        return self._mean + self._scale * mean, self._scale * np.sqrt(variance)
