"""Newmark time stepping (gamma = 1/2, beta = 1/4 by default) with a Newton solve per
step that reuses its factorized tangent across steps.

A step maps an immutable :class:`~vfedema.voicing.settings.NewmarkState` (u, v, a as free-dof vectors, cm, cm/s,
cm/s^2) to the next one. For M a + C v + f(u) = 0 with

    a_{n+1} = (u_{n+1} - u_n - dt v_n) / (beta dt^2) - (1/(2 beta) - 1) a_n
    v_{n+1} = v_n + dt ((1 - gamma) a_n + gamma a_{n+1})

the step solves R(u_{n+1}) = M a_{n+1} + C v_{n+1} + f(u_{n+1}) = 0 with Jacobian
J = M / (beta dt^2) + gamma C / (beta dt) + K(u).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from .settings import NewmarkParameters, NewmarkState, SolverOptions

__all__ = [
    "DivergenceError",
    "NewmarkParameters",
    "NewmarkState",
    "SolverOptions",
    "SolverStats",
    "newmark_kinematics",
    "newmark_newton_step",
]

log = logging.getLogger(__name__)


class DivergenceError(RuntimeError):
    """A time step that failed (Newton, NaN or an inverted element); says where."""


@dataclass
class SolverStats:
    iterations: int = 0
    factorizations: int = 0
    factor_reuses: int = 0  # kept factors taken instead of a factorization
    unchecked: int = 0  # steps whose last update was accepted on its predicted residual
    steps: int = 0
    max_iterations: int = 0
    per_step: list = field(default_factory=list)


@njit(cache=True)
def newmark_kinematics(x, u, v, a, dt, beta, gamma, v_out, a_out):
    """v_out, a_out <- v_{n+1}, a_{n+1} (cm/s, cm/s^2) of the trial u_{n+1} = ``x`` (cm)
    from u_n, v_n, a_n = ``u``, ``v``, ``a``: the module's update formulas in one pass
    (:meth:`~vfedema.voicing.settings.NewmarkParameters.kinematics` in numpy)."""
    c = 1.0 / (beta * dt * dt)
    d = 0.5 / beta - 1.0
    for i in range(x.size):
        an = (x[i] - u[i] - dt * v[i]) * c - d * a[i]
        a_out[i] = an
        v_out[i] = v[i] + dt * ((1.0 - gamma) * a[i] + gamma * an)


@njit(cache=True)
def _extrapolate(u, v, a, a_prev, dt, beta, out):
    """out <- u + dt v + dt^2 ((1/2 - beta) a + beta (2 a - a_prev)) (cm), the
    acceleration predictor of :meth:`~vfedema.voicing.settings.NewmarkParameters.predictor`."""
    for i in range(u.size):
        out[i] = u[i] + dt * v[i] + dt * dt * ((0.5 - beta) * a[i] + beta * (2.0 * a[i] - a_prev[i]))


def _kinematics(p: NewmarkParameters, x: np.ndarray, s: NewmarkState) -> tuple[np.ndarray, np.ndarray]:
    """(v_{n+1}, a_{n+1}) of ``x``: :meth:`NewmarkParameters.kinematics`, compiled."""
    v, a = np.empty_like(x), np.empty_like(x)
    newmark_kinematics(x, s.u, s.v, s.a, p.dt, p.beta, p.gamma, v, a)
    return v, a


def _predictor(p: NewmarkParameters, s: NewmarkState, kind: str) -> np.ndarray:
    """:meth:`NewmarkParameters.predictor`, its acceleration form compiled."""
    has_history = s.u_prev is not None and s.u_prev2 is not None
    if (kind == "displacement" and has_history) or s.a_prev is None:  # the parabola, or no a_{n-1}
        return p.predictor(s, kind)
    out = np.empty_like(s.u)
    _extrapolate(s.u, s.v, s.a, s.a_prev, p.dt, p.beta, out)
    return out


def _refactor(lin, x: np.ndarray, stats: SolverStats) -> None:
    """A new factor of the step Jacobian at ``x``, or a kept one (:class:`~vfedema.linalg.reuse.ReusedLU`)."""
    if lin.factor(x):
        stats.factorizations += 1
    else:
        stats.factor_reuses += 1


def _predicted_converged(rn: float, ratio: float, tol: float, predict_ratio: float) -> bool:
    """Whether the update from the residual ``rn`` (dyn) is predicted to converge:
    rn * max(predict_ratio, ratio) <= tol, ``ratio`` the last ratio of successive
    residuals (0 before there is one); never with predict_ratio = 0."""
    return predict_ratio > 0.0 and rn * max(predict_ratio, ratio) <= tol


def newmark_newton_step(
    s: NewmarkState,
    p: NewmarkParameters,
    opts: SolverOptions,
    residual: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
    lin,
    stats: SolverStats,
    *,
    kinematics: bool = True,
    update: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
) -> NewmarkState:
    """One Newmark step. ``residual(u, v, a)`` is M a + C v + f(u); ``lin`` a linear
    solver of the step Jacobian (:mod:`vfedema.linalg`) with ``ready``,
    ``factor(x)`` (whether it factored anew) and ``solve(b, x)``. With ``kinematics=False`` the residual gets
    v = a = None (it has the Newmark kinematics built in, see
    :class:`~vfedema.voicing.model.StepResidual`) and v, a are computed once, at convergence.
    ``update(x, x + dx)``, if given, may change each Newton update before its residual
    is evaluated (the contact's :meth:`~vfedema.voicing.model.ContactCoupling.cubic_step`);
    convergence is still judged by the residual. With ``opts.predict_ratio`` > 0 the
    last update is accepted unevaluated where the residual before it, times
    max(predict_ratio, the last ratio of successive residuals), is within the
    tolerance (:class:`~vfedema.voicing.settings.SolverOptions`). Raises :class:`DivergenceError` if Newton fails."""
    kin = (lambda x, s: _kinematics(p, x, s)) if kinematics else (lambda x, s: (None, None))
    x = _predictor(p, s, opts.predictor)
    v, a = kin(x, s)
    r = residual(x, v, a)
    rn = float(np.linalg.norm(r))
    tol = max(opts.abs_tol, opts.rel_tol * rn)
    hist = [rn]
    it = 0
    ratio = 0.0  # the last ratio of successive residuals (none yet)
    unchecked = False
    if not lin.ready or not opts.reuse:
        _refactor(lin, x, stats)
    while rn > tol:
        if it >= opts.max_iter or not np.isfinite(rn):
            raise DivergenceError(
                f"Newton did not converge at t = {s.t + p.dt:.6g} s after {it} iterations: "
                f"|R| {hist[0]:.3e} -> {hist[-1]:.3e} dyn (tolerance {tol:.3e})"
            )
        dx = lin.solve(-r, x)
        x = x + dx if update is None else update(x, x + dx)
        it += 1
        if _predicted_converged(rn, ratio, tol, opts.predict_ratio):
            unchecked = True
            stats.unchecked += 1
            break
        v, a = kin(x, s)
        r = residual(x, v, a)
        new = float(np.linalg.norm(r))
        ratio = new / rn if rn > 0 else 0.0
        hist.append(new)
        rn = new
        slow = ratio > opts.slow_ratio and not lin.contact_changed(x)
        if rn > tol and (not opts.reuse or slow or it % opts.max_reuse_iters == 0):
            _refactor(lin, x, stats)  # at the current iterate: never twice at one point
    stats.iterations += it
    stats.steps += 1
    stats.max_iterations = max(stats.max_iterations, it)
    stats.per_step.append(it)
    if unchecked or not kinematics:
        v, a = _kinematics(p, x, s)
    return NewmarkState(s.t + p.dt, x, v, a, s.a, s.u, s.u_prev)
