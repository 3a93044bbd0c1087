"""Newmark time stepping (gamma = 1/2, beta = 1/4 by default) with a Newton solve per
step that reuses its factorized tangent across steps.

A step maps an immutable :class:`NewmarkState` (u, v, a as free-dof vectors, cm, cm/s,
cm/s^2) to the next one. For M a + C v + f(u) = 0 with

    a_{n+1} = (u_{n+1} - u_n - dt v_n) / (beta dt^2) - (1/(2 beta) - 1) a_n
    v_{n+1} = v_n + dt ((1 - gamma) a_n + gamma a_{n+1})

the step solves R(u_{n+1}) = M a_{n+1} + C v_{n+1} + f(u_{n+1}) = 0 with Jacobian
J = M / (beta dt^2) + gamma C / (beta dt) + K(u).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

log = logging.getLogger(__name__)


class DivergenceError(RuntimeError):
    """A time step that failed (Newton, NaN or an inverted element); says where."""


@dataclass(frozen=True)
class NewmarkState:
    """Time (s), u, v, a at step n; ``a_prev`` is a_{n-1} (None at the first step),
    used only by the predictor."""

    t: float
    u: np.ndarray
    v: np.ndarray
    a: np.ndarray
    a_prev: np.ndarray | None = None


@dataclass(frozen=True)
class NewmarkParameters:
    dt: float = 5e-5
    gamma: float = 0.5
    beta: float = 0.25

    def __post_init__(self):
        if not self.dt > 0:
            raise ValueError(f"time.dt = {self.dt} must be > 0 (s)")
        if not (0 < self.beta <= 0.5 and 0 < self.gamma <= 1):
            raise ValueError(f"Newmark beta = {self.beta}, gamma = {self.gamma} out of range (0,0.5], (0,1]")

    @property
    def c_a(self) -> float:
        return 1.0 / (self.beta * self.dt**2)

    @property
    def c_v(self) -> float:
        return self.gamma / (self.beta * self.dt)

    def kinematics(self, u_new: np.ndarray, s: NewmarkState) -> tuple[np.ndarray, np.ndarray]:
        """(v_{n+1}, a_{n+1}) for a trial u_{n+1}."""
        dt, b, g = self.dt, self.beta, self.gamma
        a = (u_new - s.u - dt * s.v) / (b * dt * dt) - (0.5 / b - 1.0) * s.a
        v = s.v + dt * ((1.0 - g) * s.a + g * a)
        return v, a

    def affine(self, s: NewmarkState) -> tuple[np.ndarray, np.ndarray]:
        """(a0, v0) with a_{n+1} = c_a u_{n+1} + a0 and v_{n+1} = c_v u_{n+1} + v0: the
        kinematics are affine in the unknown, so the linear terms of the step residual
        are (c_a M + c_v C + K) u + M a0 + C v0."""
        dt, b, g = self.dt, self.beta, self.gamma
        a0 = -(s.u + dt * s.v) / (b * dt * dt) - (0.5 / b - 1.0) * s.a
        v0 = s.v + dt * ((1.0 - g) * s.a + g * a0)
        return a0, v0

    def predictor(self, s: NewmarkState) -> np.ndarray:
        """Newmark's displacement update with a_{n+1} extrapolated linearly,
        a_{n+1} ~ 2 a_n - a_{n-1}: u_n + dt v_n + dt^2 ((1/2 - beta) a_n + beta (2 a_n -
        a_{n-1})); the constant-acceleration u_n + dt v_n + dt^2/2 a_n without a_{n-1}.
        It only sets Newton's starting point: on the paper case it cut the residual at
        the start of a step 4x and the iterations by 5% (3,000 steps)."""
        dt, b = self.dt, self.beta
        if s.a_prev is None:
            return s.u + dt * s.v + 0.5 * dt * dt * s.a
        return s.u + dt * s.v + dt * dt * ((0.5 - b) * s.a + b * (2.0 * s.a - s.a_prev))


@dataclass(frozen=True)
class SolverOptions:
    """Newton options per time step.

    Converged when ||R|| <= max(abs_tol, rel_tol ||R(predictor)||) (dyn). The defaults
    (1e-3 dyn, 1e-5) are looser than the reference code's (1e-8, 1e-10). Measured on
    the full paper run (8,191 steps, LDL^T solver, consistent contact) against
    1e-8/1e-10: F0, SPL, p_rms, mean and AC flow, max |u| and the volume means of both
    damage measures change by <= 1.3e-5 relative, the flow history by 8.3e-5 of its
    maximum, the per-cell viscous dissipation by 4.0e-4 and the strain energy rate by
    8.1e-5 (L2, relative), for 2.44 instead of 6.24 Newton iterations per step (32 s
    instead of 68 s). 1e-2 dyn measured the same accuracy (3.5e-4 per cell) for 2.08
    iterations per step (25 s); the default keeps a margin for finer meshes, whose
    nodal forces are smaller.
    ``reuse``: keep the factorized Jacobian across iterations and steps; refactor when
    the residual falls by less than ``slow_ratio`` per iteration (unless the contact
    set changed in that iteration, as the linear solver's ``contact_changed(x)``
    says), or after ``max_reuse_iters`` iterations of one step. (With contact added exactly by the
    low-rank update, slow iterations come from contact switching, which refactoring
    does not cure: 0.9 instead of 0.5 cut a paper run's factorizations from 153 to 37.)
    ``contact_update``: keep contact out of the factorization and add it exactly by a
    low-rank update (see :mod:`vfedema.linalg`), so contact switching needs no
    refactorization.
    ``linear_solver``: "ldl" (default) and "cholesky" factor the symmetric part of the
    step Jacobian (everything but the follower-pressure tangent, which is
    non-symmetric and, left out, did not change the iterations: 2.312 vs 2.312 per
    step over 3,000 paper steps): "ldl" as a supernodal LDL^T kept in float32 blocks
    (:mod:`vfedema.linalg.ldl`; 3x faster solves than CHOLMOD's), "cholesky" by
    CHOLMOD (cholespy; its factor is float64 whatever ``precision`` says). "lu"
    factors the full Jacobian by SuperLU.
    ``precision``: "single" factors in float32 (the factor is only an approximate
    inverse for the Newton iteration, whose residual stays float64: the iterations
    did not change), "double" in float64.
    """

    abs_tol: float = 1e-3
    rel_tol: float = 1e-5
    max_iter: int = 30
    reuse: bool = True
    slow_ratio: float = 0.9
    max_reuse_iters: int = 10
    contact_update: bool = True
    linear_solver: str = "ldl"
    precision: str = "single"

    def __post_init__(self):
        if self.precision not in ("single", "double"):
            raise ValueError(f"solver.precision = {self.precision!r} must be 'single' or 'double'")
        if self.linear_solver not in ("ldl", "cholesky", "lu"):
            raise ValueError(f"solver.linear_solver = {self.linear_solver!r} must be 'ldl', 'cholesky' or 'lu'")

    @property
    def factor_dtype(self):
        return np.float32 if self.precision == "single" else np.float64


@dataclass
class SolverStats:
    iterations: int = 0
    factorizations: int = 0
    steps: int = 0
    max_iterations: int = 0
    per_step: list = field(default_factory=list)


def newmark_newton_step(
    s: NewmarkState,
    p: NewmarkParameters,
    opts: SolverOptions,
    residual: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
    lin,
    stats: SolverStats,
    *,
    kinematics: bool = True,
) -> NewmarkState:
    """One Newmark step. ``residual(u, v, a)`` is M a + C v + f(u); ``lin`` a linear
    solver of the step Jacobian (:mod:`vfedema.linalg`) with ``ready``,
    ``factor(x)`` and ``solve(b, x)``. With ``kinematics=False`` the residual gets
    v = a = None (it has the Newmark kinematics built in, see
    :meth:`NewmarkParameters.affine`) and v, a are computed once, at convergence.
    Raises :class:`DivergenceError` if Newton fails."""
    kin = p.kinematics if kinematics else (lambda x, s: (None, None))
    x = p.predictor(s)
    v, a = kin(x, s)
    r = residual(x, v, a)
    rn = float(np.linalg.norm(r))
    tol = max(opts.abs_tol, opts.rel_tol * rn)
    hist = [rn]
    it = 0
    if not lin.ready or not opts.reuse:
        lin.factor(x)
        stats.factorizations += 1
    while rn > tol:
        if it >= opts.max_iter or not np.isfinite(rn):
            raise DivergenceError(
                f"Newton did not converge at t = {s.t + p.dt:.6g} s after {it} iterations: "
                f"|R| {hist[0]:.3e} -> {hist[-1]:.3e} dyn (tolerance {tol:.3e})"
            )
        dx = lin.solve(-r, x)
        x = x + dx
        v, a = kin(x, s)
        r = residual(x, v, a)
        new = float(np.linalg.norm(r))
        it += 1
        ratio = new / rn if rn > 0 else 0.0
        hist.append(new)
        rn = new
        slow = ratio > opts.slow_ratio and not lin.contact_changed(x)
        if rn > tol and (not opts.reuse or slow or it % opts.max_reuse_iters == 0):
            lin.factor(x)  # at the current iterate: never twice at one point
            stats.factorizations += 1
    stats.iterations += it
    stats.steps += 1
    stats.max_iterations = max(stats.max_iterations, it)
    stats.per_step.append(it)
    if not kinematics:
        v, a = p.kinematics(x, s)
    return NewmarkState(s.t + p.dt, x, v, a, s.a)
