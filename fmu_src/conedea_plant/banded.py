"""Band matrices with three sub- and super-diagonals, the shape of every matrix of the model.

A :class:`Band` wraps the (7, N) LAPACK general band storage ``ab[3 + i - j, j] = A[i, j]`` and
offers what the model needs: products, solves (LU with pivoting, or Cholesky for symmetric
positive-definite matrices), a positive-definiteness test, the inertia (the number of negative
eigenvalues, from ``L D L^T``), the dense and the sparse form. Every operation
costs O(N).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from numba import njit

from .kernels import BANDWIDTH, band_matvec


@njit(cache=True)
def _negative_pivots(ab):
    """Negative pivots of ``L D L^T`` (no pivoting) of the symmetric band matrix ``ab`` (3, 3)."""
    N = ab.shape[1]
    L = np.zeros((N, BANDWIDTH + 1))  # L[i, i - k] for i - k = 1..3
    d = np.empty(N)
    negative = 0
    for j in range(N):
        s = ab[BANDWIDTH, j]
        for k in range(max(0, j - BANDWIDTH), j):
            s -= L[j, j - k] ** 2 * d[k]
        d[j] = s if s != 0.0 else 1e-300 * (abs(ab[BANDWIDTH, j]) + 1e-300)
        if d[j] < 0.0:
            negative += 1
        for i in range(j + 1, min(N, j + BANDWIDTH + 1)):
            a = ab[BANDWIDTH + i - j, j]
            for k in range(max(0, i - BANDWIDTH), j):
                a -= L[i, i - k] * L[j, j - k] * d[k]
            L[i, i - j] = a / d[j]
    return negative


class Band:
    """An N x N matrix with bandwidth 3 in general band storage."""

    __slots__ = ("ab",)

    def __init__(self, ab: np.ndarray):
        self.ab = np.asarray(ab, dtype=float)

    @property
    def size(self) -> int:
        return self.ab.shape[1]

    def __add__(self, other: "Band") -> "Band":
        return Band(self.ab + other.ab)

    def __sub__(self, other: "Band") -> "Band":
        return Band(self.ab - other.ab)

    def __mul__(self, factor: float) -> "Band":
        return Band(self.ab * factor)

    __rmul__ = __mul__

    def __matmul__(self, x: np.ndarray) -> np.ndarray:
        return band_matvec(self.ab, np.ascontiguousarray(x, dtype=float))

    def toarray(self) -> np.ndarray:
        N = self.size
        A = np.zeros((N, N))
        for d in range(-BANDWIDTH, BANDWIDTH + 1):
            i = np.arange(max(0, -d), min(N, N - d))
            A[i, i + d] = self.ab[BANDWIDTH - d, i + d]
        return A

    def tosparse(self):
        """The matrix as ``scipy.sparse`` CSR (O(N) memory), for solvers that want it."""
        import scipy.sparse as sps

        offsets = np.arange(BANDWIDTH, -BANDWIDTH - 1, -1)  # row r of ab holds the diagonal j - i = 3 - r
        return sps.dia_matrix((self.ab, offsets), shape=(self.size, self.size)).tocsr()

    @classmethod
    def from_dense(cls, A: np.ndarray) -> "Band":
        N = A.shape[0]
        ab = np.zeros((2 * BANDWIDTH + 1, N))
        for d in range(-BANDWIDTH, BANDWIDTH + 1):
            i = np.arange(max(0, -d), min(N, N - d))
            ab[BANDWIDTH - d, i + d] = A[i, i + d]
        return cls(ab)

    def submatrix(self, keep: int) -> "Band":
        """The leading ``keep`` x ``keep`` block (used to hold the last coordinate, z_n, fixed)."""
        ab = self.ab[:, :keep].copy()
        for d in range(1, BANDWIDTH + 1):  # sub-diagonal entries of the dropped rows
            ab[BANDWIDTH + d, max(0, keep - d):keep] = 0.0
        return Band(ab)

    def solve(self, b: np.ndarray) -> np.ndarray:
        """``A^-1 b`` by banded LU with partial pivoting (LAPACK gbsv)."""
        return sla.solve_banded((BANDWIDTH, BANDWIDTH), self.ab, b, check_finite=False)

    def cholesky(self) -> "BandCholesky":
        """Cholesky factor of a symmetric positive-definite band matrix (raises LinAlgError if not)."""
        return BandCholesky(sla.cholesky_banded(self.ab[: BANDWIDTH + 1], lower=False, check_finite=False))

    def negative_eigenvalues(self) -> int:
        """How many eigenvalues of this symmetric matrix are negative: the negative pivots of its
        ``L D L^T`` factorisation (Sylvester's law of inertia; the Sturm count of FE eigensolvers)."""
        return int(_negative_pivots(np.ascontiguousarray(self.ab)))

    def is_positive_definite(self) -> bool:
        try:
            self.cholesky()
        except np.linalg.LinAlgError:
            return False
        return True


class BandCholesky:
    """A stored banded Cholesky factor: repeated solves at O(N) each."""

    __slots__ = ("factor",)

    def __init__(self, factor: np.ndarray):
        self.factor = factor

    def solve(self, b: np.ndarray) -> np.ndarray:
        return sla.cho_solve_banded((self.factor, False), b, check_finite=False)


# ----------------------------------------------------------------------------- band LU (numba)
@njit(cache=True)
def band_lu(ab, W, piv):
    """LU with partial pivoting of the (3, 3) band matrix ``ab`` into ``W`` (N, 10), LINPACK style.

    ``W[i, j - i + 3]`` holds row i, column j for ``j`` in ``i-3 .. i+6`` (pivoting fills up to
    6 super-diagonals). Returns False if a pivot is zero.
    """
    N = ab.shape[1]
    for i in range(N):
        for c in range(10):
            W[i, c] = 0.0
        for j in range(max(0, i - 3), min(N, i + 4)):
            W[i, j - i + 3] = ab[3 + i - j, j]
    for k in range(N):
        last = min(N - 1, k + 3)
        p = k
        best = abs(W[k, 3])
        for i in range(k + 1, last + 1):
            a = abs(W[i, k - i + 3])
            if a > best:
                best = a
                p = i
        piv[k] = p
        if best == 0.0 or not np.isfinite(best):
            return False
        jend = min(N - 1, k + 6)
        if p != k:
            for j in range(k, jend + 1):
                t = W[k, j - k + 3]
                W[k, j - k + 3] = W[p, j - p + 3] if j - p + 3 <= 9 else 0.0
                if j - p + 3 <= 9:
                    W[p, j - p + 3] = t
        pivot = W[k, 3]
        for i in range(k + 1, last + 1):
            m = W[i, k - i + 3] / pivot
            W[i, k - i + 3] = m
            if m != 0.0:
                for j in range(k + 1, jend + 1):
                    W[i, j - i + 3] -= m * W[k, j - k + 3]
    return True


@njit(cache=True)
def band_lu_solve(W, piv, b):
    """Solve in place with the factors of :func:`band_lu`."""
    N = b.shape[0]
    for k in range(N):
        p = piv[k]
        if p != k:
            t = b[k]
            b[k] = b[p]
            b[p] = t
        for i in range(k + 1, min(N, k + 4)):
            b[i] -= W[i, k - i + 3] * b[k]
    for k in range(N - 1, -1, -1):
        s = b[k]
        for j in range(k + 1, min(N, k + 7)):
            s -= W[k, j - k + 3] * b[j]
        b[k] = s / W[k, 3]
