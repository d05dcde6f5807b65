"""Small linear algebra of fixed rounding: the same bits on every CPU and BLAS kernel.

NumPy's ``@``, ``dot`` and ``linalg`` go through OpenBLAS/LAPACK, whose kernel is
chosen at run time for the CPU (``OPENBLAS_CORETYPE``): Haswell, SkylakeX or
Prescott kernels sum in different orders and with or without fused multiply-adds,
so the last digits of a product depend on the machine, and a planner that compares
two nearly equal makespans may take another branch. The planners' matrices are tiny
(3 × 3, a few dozen rows), so they are handled here in plain Python floats, each
operation in a fixed order: explicit formulas, :func:`math.fsum` for sums of
products, and the cyclic Jacobi method for symmetric eigenproblems.

NumPy's own loops of ``arctan2``, ``log``, ``exp`` and ``power`` are chosen for the
CPU too (AVX-512, AVX2 or baseline: ``NPY_DISABLE_CPU_FEATURES`` shows it), and their
last digits differ between them; :func:`arctan2` and :func:`log_sum` take the
C library's functions, element by element, as the closed form (``math``) does.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

#: Jacobi sweeps at most; a symmetric matrix of a few rows converges in 4 to 8.
JACOBI_SWEEPS = 64


def dot2(matrix: FloatArray, vector: Sequence[float] | FloatArray) -> FloatArray:
    """``matrix @ vector`` for an (n, 2) matrix, as the two-term sum of products per row."""
    m = np.asarray(matrix, dtype=float)
    return np.asarray(m[:, 0] * float(vector[0]) + m[:, 1] * float(vector[1]))


def det3(rows: Sequence[Sequence[float]]) -> float:
    """Determinant of a 3 × 3 matrix by cofactors along the first row."""
    (a, b, c), (d, e, f), (g, h, i) = rows
    return a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)


def solve3(rows: Sequence[Sequence[float]], rhs: Sequence[float]) -> tuple[float, float, float]:
    """The solution of a 3 × 3 system by Cramer's rule (the caller rules out det = 0)."""
    det = det3(rows)
    solution = []
    for k in range(3):
        replaced = [[rhs[r] if col == k else rows[r][col] for col in range(3)] for r in range(3)]
        solution.append(det3(replaced) / det)
    return solution[0], solution[1], solution[2]


def symmetric_eigen(matrix: Sequence[Sequence[float]]) -> tuple[list[float], list[list[float]]]:
    """Eigenvalues (descending) and unit eigenvectors of a small symmetric matrix.

    The cyclic Jacobi method (Golub & Van Loan, *Matrix Computations*, Alg. 8.5.3):
    rotations in the planes (p, q) in row order until every off-diagonal element is
    negligible against its diagonal pair, at most :data:`JACOBI_SWEEPS` sweeps.
    Returns ``(values, vectors)`` with ``vectors[k]`` the eigenvector of
    ``values[k]``; its sign is fixed so that its largest component (the first of
    equal ones) is positive, which does not depend on the rotations taken.
    """
    a = [[float(x) for x in row] for row in matrix]
    n = len(a)
    v = [[1.0 if i == j else 0.0 for j in range(n)] for i in range(n)]
    for _ in range(JACOBI_SWEEPS):
        rotated = False
        for p in range(n - 1):
            for q in range(p + 1, n):
                apq = a[p][q]
                if apq == 0.0 or abs(apq) <= 1e-18 * math.sqrt(abs(a[p][p] * a[q][q])):
                    a[p][q] = a[q][p] = 0.0
                    continue
                rotated = True
                tau = (a[q][q] - a[p][p]) / (2.0 * apq)
                t = math.copysign(1.0, tau) / (abs(tau) + math.sqrt(1.0 + tau * tau))
                c = 1.0 / math.sqrt(1.0 + t * t)
                s = t * c
                for k in range(n):  # A ← A·J (columns p, q)
                    akp, akq = a[k][p], a[k][q]
                    a[k][p] = c * akp - s * akq
                    a[k][q] = s * akp + c * akq
                for k in range(n):  # A ← Jᵀ·A (rows p, q)
                    apk, aqk = a[p][k], a[q][k]
                    a[p][k] = c * apk - s * aqk
                    a[q][k] = s * apk + c * aqk
                a[p][q] = a[q][p] = 0.0
                for k in range(n):  # V ← V·J
                    vkp, vkq = v[k][p], v[k][q]
                    v[k][p] = c * vkp - s * vkq
                    v[k][q] = s * vkp + c * vkq
        if not rotated:
            break
    order = sorted(range(n), key=lambda k: -a[k][k])
    values = [a[k][k] for k in order]
    vectors = []
    for k in order:
        column = [v[i][k] for i in range(n)]
        largest = max(range(n), key=lambda i: abs(column[i]))
        sign = 1.0 if column[largest] > 0.0 else -1.0
        vectors.append([sign * x for x in column])
    return values, vectors


def principal_axes(centred: FloatArray) -> tuple[list[float], list[list[float]]]:
    """Principal axes of centred (n, d) points, largest spread first: ``(spreads, axes)``.

    What ``numpy.linalg.svd(centred)`` gives as singular values and the rows of Vᵀ,
    from the eigenvectors of the scatter matrix CᵀC (:func:`symmetric_eigen`, its
    sums by :func:`math.fsum`). Each spread is the root sum of squares of the points'
    projections on its axis, computed from the points themselves, so a flat or
    collinear set shows a spread of the order of the rounding of its coordinates, as
    with the SVD. Axes are signed as in :func:`symmetric_eigen`.
    """
    c = np.asarray(centred, dtype=float)
    d = c.shape[1]
    columns = [c[:, i] for i in range(d)]
    scatter = [[math.fsum((columns[i] * columns[j]).tolist()) for j in range(d)] for i in range(d)]
    _, axes = symmetric_eigen(scatter)
    spreads = []
    for axis in axes:
        projection = project(c, axis)
        spreads.append(math.sqrt(math.fsum((projection * projection).tolist())))
    return spreads, axes


def project(points: FloatArray, axis: Sequence[float] | FloatArray) -> FloatArray:
    """``points @ axis`` for (n, d) points, summed term by term in coordinate order."""
    p = np.asarray(points, dtype=float)
    total = p[:, 0] * float(axis[0])
    for i in range(1, p.shape[1]):
        total = total + p[:, i] * float(axis[i])
    return np.asarray(total)


def least_squares(x: FloatArray, y: FloatArray) -> FloatArray:
    """Minimum-norm least-squares coefficients β of y ≈ x·β, like ``numpy.linalg.lstsq``.

    Through the normal equations: the eigen-decomposition of xᵀx
    (:func:`symmetric_eigen`, sums by :func:`math.fsum`), inverting the eigenvalues
    above 1e-12 of the largest (smaller ones are rank deficiency: their directions
    get no weight, as in the pseudo-inverse). For the well-conditioned z-scored designs
    of a study; for ill-conditioned ones the normal equations lose digits that an
    SVD of x would keep.
    """
    a = np.asarray(x, dtype=float)
    b = np.asarray(y, dtype=float)
    p = a.shape[1]
    cols = [a[:, j] for j in range(p)]
    gram = [[math.fsum((cols[i] * cols[j]).tolist()) for j in range(p)] for i in range(p)]
    moment = [math.fsum((cols[i] * b).tolist()) for i in range(p)]
    values, vectors = symmetric_eigen(gram)
    top = values[0] if values else 0.0
    beta = [0.0] * p
    for value, vector in zip(values, vectors, strict=True):
        if not value > 1e-12 * top:
            continue
        weight = math.fsum(vector[i] * moment[i] for i in range(p)) / value
        beta = [beta[i] + weight * vector[i] for i in range(p)]
    return np.array(beta)


def arcsin(values: FloatArray) -> FloatArray:
    """``numpy.arcsin`` of an array of any shape by :func:`math.asin`, element by element
    (NumPy's own loop is CPU-dispatched: AVX-512 and AVX2 round differently)."""
    array = np.asarray(values, dtype=float)
    return np.array([math.asin(v) for v in array.ravel().tolist()]).reshape(array.shape)


def arctan2(y: FloatArray, x: FloatArray) -> FloatArray:
    """``numpy.arctan2`` of 1-D arrays by :func:`math.atan2`, element by element."""
    return np.array([math.atan2(a, b) for a, b in zip(y.tolist(), x.tolist(), strict=True)])


def log_sum(values: FloatArray) -> float:
    """Σ log(v) by :func:`math.log` and :func:`math.fsum` (``numpy.log`` is CPU-dispatched)."""
    return math.fsum(map(math.log, np.asarray(values, dtype=float).ravel().tolist()))
