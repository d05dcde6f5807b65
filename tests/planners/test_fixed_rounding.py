"""The fixed-rounding replacements of BLAS/LAPACK calls against NumPy's, and across kernels.

planners.linalg (Jacobi eigenvectors, Cramer's rule, least squares), the exact
minimax point of a group, the block tridiagonal solver of the touring barrier and the
SQP of the stop positions each agree with the library routine they replace to
rounding; and a few of them give the same bits under OpenBLAS's Prescott and Haswell
kernels and NumPy's baseline loops (subprocesses) as in this process.
"""

from __future__ import annotations

import itertools
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from planners.linalg import (
    det3,
    least_squares,
    principal_axes,
    solve3,
    symmetric_eigen,
)
from planners.sqp import minimise_linear
from planners.stop_positions import Chain, minimax_point, optimise_chain
from planners.touring import block_tridiagonal_solve, touching_points
from tests.helpers import ROOT, make_scenario


@pytest.mark.parametrize("size", [2, 3, 6])
def test_jacobi_eigen_matches_numpy(size: int) -> None:
    rng = np.random.default_rng(size)
    for _ in range(20):
        a = rng.normal(size=(size, size))
        matrix = a + a.T
        values, vectors = symmetric_eigen(matrix.tolist())
        expected = np.linalg.eigh(matrix)[0][::-1]
        assert values == pytest.approx(expected.tolist(), abs=1e-12)
        for value, vector in zip(values, vectors, strict=True):
            v = np.array(vector)
            assert np.abs(matrix @ v - value * v).max() < 1e-12
            assert max(vector, key=abs) > 0.0  # the sign convention


def test_principal_axes_are_the_svd_of_the_points() -> None:
    rng = np.random.default_rng(1)
    points = rng.normal(size=(30, 3)) * [5.0, 2.0, 0.5]
    centred = points - points.mean(axis=0)
    spreads, axes = principal_axes(centred)
    _, singular, basis = np.linalg.svd(centred, full_matrices=False)
    assert spreads == pytest.approx(singular.tolist(), rel=1e-12)
    for axis, row in zip(axes, basis, strict=True):
        assert abs(float(np.dot(axis, row))) == pytest.approx(1.0, abs=1e-12)
    flat = centred * [1.0, 1.0, 0.0]  # coplanar: the third spread is rounding only
    assert principal_axes(flat)[0][2] < 1e-12 * principal_axes(flat)[0][0]


def test_cramer_solves_three_by_three() -> None:
    rng = np.random.default_rng(2)
    for _ in range(20):
        rows = rng.normal(size=(3, 3))
        rhs = rng.normal(size=3)
        assert det3(rows.tolist()) == pytest.approx(float(np.linalg.det(rows)), rel=1e-9)
        solution = solve3(rows.tolist(), rhs.tolist())
        assert np.allclose(solution, np.linalg.solve(rows, rhs), rtol=1e-9, atol=1e-12)


def test_least_squares_is_the_minimum_norm_solution() -> None:
    rng = np.random.default_rng(3)
    x = rng.normal(size=(40, 4))
    y = rng.normal(size=40)
    assert np.allclose(least_squares(x, y), np.linalg.lstsq(x, y, rcond=None)[0], atol=1e-12)
    repeated = np.column_stack([x, x[:, 0]])  # rank deficient: weight split evenly
    expected = np.linalg.lstsq(repeated, y, rcond=None)[0]
    assert np.allclose(least_squares(repeated, y), expected, atol=1e-12)


def brute_force_minimax(tasks: np.ndarray) -> float:
    """Longest flight at the best basis point of every support set of 1–3 tasks."""
    xy, h = tasks[:, :2], tasks[:, 2] ** 2
    best = math.inf
    for size in (1, 2, 3):
        for subset in itertools.combinations(range(len(tasks)), size):
            a = xy[subset[0]]
            if size == 1:
                w = a
            else:
                rows = xy[list(subset[1:])] - a
                rhs = (rows**2).sum(axis=1) + h[list(subset[1:])] - h[subset[0]]
                if size == 2:
                    w = a + rows[0] * rhs[0] / (2.0 * float((rows[0] ** 2).sum()))
                else:
                    if abs(np.linalg.det(rows)) < 1e-9:
                        continue
                    w = a + np.linalg.solve(2.0 * rows, rhs)
            best = min(best, float(np.sqrt(((xy - w) ** 2).sum(axis=1) + h).max()))
    return best


def test_minimax_point_is_exact() -> None:
    rng = np.random.default_rng(4)
    for size in (2, 3, 5, 8):
        for _ in range(10):
            tasks = [
                (float(x), float(y), float(z))
                for x, y, z in rng.uniform([0, 0, 0], [40, 40, 20], size=(size, 3))
            ]
            scenario = make_scenario(tasks, range_=100.0)
            point, farthest = minimax_point(scenario, list(range(size)))
            assert farthest == pytest.approx(brute_force_minimax(np.array(tasks)), rel=1e-12)
            gaps = np.sqrt(
                ((np.array(tasks)[:, :2] - point) ** 2).sum(axis=1) + [t[2] ** 2 for t in tasks]
            )
            assert float(gaps.max()) == pytest.approx(farthest, rel=1e-15)


def test_block_tridiagonal_solve_matches_a_dense_solve() -> None:
    rng = np.random.default_rng(5)
    for m in (1, 2, 7, 40):
        # symmetric 2×2 blocks, as the barrier's Hessian has: D_k dominant, E_k coupling
        d11, d22 = 4.0 + rng.random(m), 4.0 + rng.random(m)
        d12 = rng.uniform(-1.0, 1.0, m)
        e11, e12, e22 = (rng.uniform(-1.0, 1.0, m - 1) for _ in range(3))
        dense = np.zeros((2 * m, 2 * m))
        for k in range(m):
            dense[2 * k : 2 * k + 2, 2 * k : 2 * k + 2] = [[d11[k], d12[k]], [d12[k], d22[k]]]
            if k:
                block = [[e11[k - 1], e12[k - 1]], [e12[k - 1], e22[k - 1]]]
                dense[2 * k : 2 * k + 2, 2 * k - 2 : 2 * k] = block
                dense[2 * k - 2 : 2 * k, 2 * k : 2 * k + 2] = block
        b = rng.normal(size=2 * m)
        solution = block_tridiagonal_solve(d11, d12, d22, e11, e12, e22, b[0::2], b[1::2])
        assert solution is not None
        assert np.allclose(solution.ravel(), np.linalg.solve(dense, b), rtol=1e-10, atol=1e-12)


def test_sqp_finds_a_minimax_of_parabolas() -> None:
    # min t s.t. t ≥ (x − 1)² + 1, t ≥ (x + 1)²: at their crossing, x = 1/4, t = 25/16
    def constraints(v: np.ndarray) -> np.ndarray:
        x, t = v
        return np.array([t - (x - 1.0) ** 2 - 1.0, t - (x + 1.0) ** 2])

    def jacobian(v: np.ndarray) -> np.ndarray:
        x, _ = v
        return np.array([[-2.0 * (x - 1.0), 1.0], [-2.0 * (x + 1.0), 1.0]])

    x, t = minimise_linear(
        np.array([0.0, 1.0]), constraints, jacobian, np.array([2.0, 10.0]), 50, 1e-12
    )
    assert x == pytest.approx(0.25, abs=1e-8)
    assert t == pytest.approx(0.75**2 + 1.0, abs=1e-8)


#: A few kernel-sensitive computations, printed as bit patterns.
_PROBE = """
import json, sys
import numpy as np
sys.path.insert(0, sys.argv[1])
from tests.planners.test_fixed_rounding import probe
print(json.dumps(probe()))
"""


def probe() -> list[str]:
    """Bit patterns of results that LAPACK/SLSQP made depend on the BLAS kernel."""
    scenario = make_scenario(
        [(10.0, 5.0, 3.0), (14.0, 9.0, 1.0), (30.0, 2.0, 4.0), (33.0, 12.0, 2.0), (50.0, 0.0, 1.0)],
        range_=12.0,
    )
    groups = ((0, 1), (2, 3), (4,))
    start = np.array([[12.0, 6.0], [31.0, 7.0], [50.0, 0.0]])
    chain = Chain(np.zeros(2), 0.0, 0.0, groups, start, np.ones(3, dtype=bool), -math.inf)
    out = [optimise_chain(scenario, chain, 40).tobytes().hex()]
    out.append(minimax_point(scenario, [0, 1, 2])[0].tobytes().hex())
    rng = np.random.default_rng(6)
    centres = rng.uniform(0, 100, size=(30, 2))
    points = touching_points(np.zeros(2), None, centres, np.full(30, 4.0), centres)
    out.append(points.tobytes().hex())
    cloud = rng.normal(size=(25, 3))
    out.append(np.array(principal_axes(cloud - cloud.mean(axis=0))[1]).tobytes().hex())
    out.append(least_squares(cloud[:, :2], cloud[:, 2]).tobytes().hex())
    return out


def _numpy_dispatch_targets() -> str:
    """NumPy's CPU-dispatched targets on this build (AVX2, AVX-512, ...), space-separated:
    disabled through ``NPY_DISABLE_CPU_FEATURES``, NumPy runs its baseline loops."""
    try:
        from numpy._core._multiarray_umath import __cpu_dispatch__
    except ImportError:  # NumPy 1.x
        from numpy.core._multiarray_umath import __cpu_dispatch__
    return " ".join(__cpu_dispatch__)


def test_the_same_bits_under_every_blas_kernel() -> None:
    """Prescott's BLAS kernels with NumPy's baseline loops, Haswell's with NumPy's own
    choice, and this process (the machine's default) give the same bits."""
    here = probe()
    for kernel, disabled in (("Prescott", _numpy_dispatch_targets()), ("Haswell", "")):
        env = {**os.environ, "OPENBLAS_CORETYPE": kernel, "NPY_DISABLE_CPU_FEATURES": disabled}
        env.pop("OPENBLAS_L2_SIZE", None)
        done = subprocess.run(
            [sys.executable, "-c", _PROBE, str(ROOT)],
            env=env,
            capture_output=True,
            text=True,
            check=True,
        )
        assert json.loads(done.stdout) == here, kernel
