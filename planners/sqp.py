"""Sequential quadratic programming of fixed rounding, for the stop-position problems.

Minimise cᵀx subject to g(x) ≥ 0 (a linear objective: the epigraph problems of
:mod:`planners.stop_positions`), the method of Kraft's SLSQP (D. Kraft, *A software
package for sequential quadratic programming*, DFVLR-FB 88-28, 1988) that SciPy's
``minimize(method="SLSQP")`` implements, written out so that every operation has a
fixed rounding. SciPy's SLSQP does its linear algebra in BLAS and LAPACK, whose
kernel is picked for the CPU at run time, so its iterates differed in the last digits
between machines and the planners' searches took other branches. Here:

- the quadratic subproblem, min ½dᵀBd + cᵀd s.t. g + J·d ≥ 0, is solved by DAQP
  (Arnström, Bemporad & Axehill, *A dual active-set solver for embedded quadratic
  programming using recursive LDLᵀ updates*, IEEE TAC 2022), a self-contained C
  library with no BLAS; if the linearised constraints are inconsistent, the violated
  ones are only asked not to get worse (J_i·d ≥ 0), which d = 0 satisfies;
- B is the BFGS approximation of the Lagrangian's Hessian, started at the identity,
  with Powell's damping (sᵀy ≥ 0.2 sᵀBs) so it stays positive definite;
- the step length minimises the L1 merit function cᵀx + Σ r_i max(0, −g_i) by
  Kraft's backtracking: Armijo with factor 0.1, the next trial at the minimum of the
  quadratic interpolation but at least 0.1 of the last, at most 10 trials; the
  penalties r_i = max(λ_i, (r_i + λ_i)/2) follow the multipliers λ;
- it stops, as Kraft's, when the QP step predicts a change below ``tolerance``
  (|cᵀd| + Σ λ_i|g_i| < tol with violation < tol) or a step changes the objective or
  moves x by less than ``tolerance`` with violation < tol, or after ``max_iterations``.

Products of matrices and vectors are :func:`numpy.einsum` without ``optimize`` (its
own loops, never BLAS), sums of vectors NumPy's pairwise sums: the same bits on every
x86-64 CPU.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import daqp  # type: ignore[import-not-found]  # compiled, no stubs
import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

#: DAQP's "no bound".
_UNBOUNDED = 1e30
#: Armijo factor and the smallest step-length reduction of one backtracking trial.
_ARMIJO = 0.1
_SHORTEST = 0.1
#: Backtracking trials per iteration.
_TRIALS = 10
#: DAQP's primal feasibility tolerance (its default, 1e-6, is coarse for seconds).
_QP_PRIMAL = 1e-10


def _solve_qp(
    hessian: FloatArray, cost: FloatArray, jacobian: FloatArray, lower: FloatArray
) -> tuple[FloatArray, FloatArray] | None:
    """(d, λ ≥ 0) of min ½dᵀHd + costᵀd s.t. jacobian·d ≥ lower; None if DAQP fails."""
    upper = np.full(len(lower), _UNBOUNDED)
    step, _, flag, info = daqp.solve(hessian, cost, jacobian, upper, lower, primal_tol=_QP_PRIMAL)
    if flag < 0 or not np.all(np.isfinite(step)):
        return None
    return np.asarray(step, dtype=float), np.maximum(-np.asarray(info["lam"], dtype=float), 0.0)


def minimise_linear(
    cost: FloatArray,
    constraints: Callable[[FloatArray], FloatArray],
    jacobian: Callable[[FloatArray], FloatArray],
    start: FloatArray,
    max_iterations: int,
    tolerance: float,
) -> FloatArray:
    """A local minimum of costᵀx subject to constraints(x) ≥ 0, from ``start`` (the
    module's SQP); the last iterate when ``max_iterations`` run out."""
    x = np.array(start, dtype=float)
    c = np.asarray(cost, dtype=float)
    size = len(x)
    g = np.asarray(constraints(x), dtype=float)
    jac = np.asarray(jacobian(x), dtype=float)
    hessian = np.eye(size)
    penalty = np.zeros(len(g))
    value = float(np.einsum("i,i->", c, x))
    for _ in range(max_iterations):
        solved = _solve_qp(hessian, c, jac, -g)
        if solved is None:  # inconsistent linearisation: violated rows must not worsen
            solved = _solve_qp(hessian, c, jac, np.where(g >= 0.0, -g, 0.0))
            if solved is None:
                break
        step, lam = solved
        violation = float(np.sum(np.maximum(-g, 0.0)))
        predicted = abs(float(np.einsum("i,i->", c, step))) + float(np.sum(lam * np.abs(g)))
        penalty = np.maximum(lam, 0.5 * (penalty + lam))
        if predicted < tolerance and violation < tolerance:
            break
        merit = value + float(np.sum(penalty * np.maximum(-g, 0.0)))
        slope = float(np.einsum("i,i->", c, step)) - float(np.sum(penalty * np.maximum(-g, 0.0)))
        if not slope < 0.0:  # not a descent direction of the merit: restart B
            if np.array_equal(hessian, np.eye(size)):
                break
            hessian = np.eye(size)
            continue
        alpha = 1.0
        for _trial in range(_TRIALS):
            trial = x + alpha * step
            g_trial = np.asarray(constraints(trial), dtype=float)
            value_trial = float(np.einsum("i,i->", c, trial))
            merit_trial = value_trial + float(np.sum(penalty * np.maximum(-g_trial, 0.0)))
            change = merit_trial - merit
            if math.isfinite(change) and change <= _ARMIJO * alpha * slope:
                break
            shrink = (
                slope / (2.0 * (slope - change / alpha)) if math.isfinite(change) else _SHORTEST
            )
            alpha *= max(shrink, _SHORTEST)
        else:
            if not math.isfinite(merit_trial):
                break
        moved = trial - x
        jac_trial = np.asarray(jacobian(trial), dtype=float)
        violation = float(np.sum(np.maximum(-g_trial, 0.0)))
        done = (
            abs(value_trial - value) < tolerance
            or math.sqrt(float(np.einsum("i,i->", moved, moved))) < tolerance
        ) and violation < tolerance
        # BFGS on the Lagrangian c − Jᵀλ: y = (J − J_trial)ᵀλ, with Powell's damping
        change_grad = np.einsum("ij,i->j", jac - jac_trial, lam)
        bs = np.einsum("ij,j->i", hessian, moved)
        sbs = float(np.einsum("i,i->", moved, bs))
        sy = float(np.einsum("i,i->", moved, change_grad))
        if sy < 0.2 * sbs:
            theta = 0.8 * sbs / (sbs - sy)
            change_grad = theta * change_grad + (1.0 - theta) * bs
            sy = float(np.einsum("i,i->", moved, change_grad))
        if sbs > 0.0 and sy > 0.0:
            hessian = (
                hessian
                - np.einsum("i,j->ij", bs, bs) / sbs
                + np.einsum("i,j->ij", change_grad, change_grad) / sy
            )
        x, g, jac, value = trial, g_trial, jac_trial, value_trial
        if done:
            break
    return x
