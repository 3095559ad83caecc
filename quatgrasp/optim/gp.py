"""A noise-free Gaussian process with incremental Cholesky updates, on quaternions or chart angles.

Kernels (unit signal variance; the GP works on standardised values with zero mean):
- `quaternion`: k(q, q') = exp(kappa ((q . q')^2 - 1)). Equal for q and -q, a Gaussian kernel on rotation
  matrices (strictly positive definite on SO(3)); like a squared exponential in rotation angle with
  length^2 = 2 / kappa for small angles. Points are canonicalised before they enter.
- `chart`: squared exponential on (phi, psi, theta) with the same length sqrt(2 / kappa), as in the paper;
  it ignores that phi wraps, the poles and the antipodes.
Adding a point costs O(t^2) (one triangular solve, one new Cholesky row and one copy of the factor into
a contiguous array, so that predictions call LAPACK's triangular solve without further copies), not O(t^3).
The mean needs no second solve: with h = L^-1 y_std, mean(x) = (L^-1 k_x) . h, and h follows from L^-1 y
and L^-1 1, each extended by one entry per new point, however the standardisation of y moves.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg.lapack import dtrtrs

from quatgrasp.errors import InputError
from quatgrasp.geometry.s3 import canonicalize, to_hyperspherical

KERNELS = ("quaternion", "chart")


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool)


def _solve_lower(L: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve L x = b for lower-triangular, Fortran-ordered L; b (t,) or (t, m).

    Column by column on purpose: OpenBLAS runs multi-column solves on its thread pool, whose wake-up costs
    milliseconds on a busy machine, while single-vector solves stay on the calling thread (~6 us at t = 200).
    """
    if b.ndim == 2:
        return np.stack([_solve_lower(L, column) for column in b.T], axis=1)
    solution, info = dtrtrs(L, b, lower=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"triangular solve failed (LAPACK info {info})")
    return solution


class GaussianProcess:
    """GP regression; `add` one observation, `predict` many at once. `capacity` sizes the buffers, which
    grow when more points arrive."""

    def __init__(self, kernel: str = "quaternion", kappa: float = 10.0, jitter: float = 1e-9,
                 capacity: int = 300) -> None:
        capacity = max(int(capacity), 1)
        if kernel not in KERNELS:
            raise InputError(f"kernel: unknown kernel '{kernel}' (expected one of {', '.join(KERNELS)})")
        if not (_is_number(kappa) and kappa > 0):
            raise InputError(f"kappa: must be a positive number, got {kappa!r}")
        if not (_is_number(jitter) and 0 < jitter < 1):
            raise InputError(f"jitter: must be a number in (0, 1), got {jitter!r}")
        self.kernel = kernel
        self.kappa = float(kappa)
        self.jitter = float(jitter)
        dim = 4 if kernel == "quaternion" else 3
        self._points = np.empty((capacity, dim))
        self._values = np.empty(capacity)
        self._cholesky = np.zeros((0, 0), order="F")
        self._whitened_values = np.empty(capacity)  # L^-1 y
        self._whitened_ones = np.empty(capacity)  # L^-1 1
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
            self._grow()
        L = np.zeros((t + 1, t + 1), order="F")
        L[:t, :t] = self._cholesky
        row = _solve_lower(self._cholesky, self._covariance(self._points[:t], x)[:, 0]) if t else np.zeros(0)
        L[t, :t] = row
        L[t, t] = diagonal = np.sqrt(max(1.0 + self.jitter - row @ row, self.jitter))
        self._cholesky = L
        self._whitened_values[t] = (value - row @ self._whitened_values[:t]) / diagonal
        self._whitened_ones[t] = (1.0 - row @ self._whitened_ones[:t]) / diagonal
        self._points[t] = x[0]
        self._values[t] = value
        self.size = t + 1
        values = self._values[: self.size]
        self._mean = float(values.mean())
        spread = float(values.std())
        self._scale = spread if spread > 0 else 1.0

    def _grow(self) -> None:
        """Double the point buffers (screened values can outnumber the budget that sized them)."""
        self._points = np.concatenate([self._points, np.empty_like(self._points)])
        for name in ("_values", "_whitened_values", "_whitened_ones"):
            buffer = getattr(self, name)
            setattr(self, name, np.concatenate([buffer, np.empty_like(buffer)]))

    def predict(self, quaternions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Posterior mean and standard deviation (in f's units) at chart quaternions (m, 4)."""
        x = self.features(np.asarray(quaternions, dtype=float))
        if self.size == 0:
            return np.full(len(x), self._mean), np.full(len(x), self._scale)
        t = self.size
        reduced = _solve_lower(self._cholesky, self._covariance(self._points[:t], x))
        whitened = (self._whitened_values[:t] - self._mean * self._whitened_ones[:t]) / self._scale
        mean = reduced.T @ whitened
        variance = np.maximum(1.0 - np.sum(reduced * reduced, axis=0), 0.0)
        return self._mean + self._scale * mean, self._scale * np.sqrt(variance)
