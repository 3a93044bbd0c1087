"""Static equilibrium of a swollen fold (p = 0), load-stepped in the swelling field."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse.linalg as spl

from .model import Discretization, SolidModel
from .properties import CellFields, SolidParameters

log = logging.getLogger(__name__)


class NewtonError(RuntimeError):
    """A Newton solve that did not converge; the message says how far it got."""


@dataclass(frozen=True)
class NewtonOptions:
    """Tolerances: stop when ||R|| <= max(abs_tol, rel_tol * ||R_0||) (dyn)."""

    abs_tol: float = 1e-8
    rel_tol: float = 1e-10
    max_iter: int = 25


@dataclass(frozen=True)
class StaticResult:
    x: np.ndarray  # (n_free,) displacement, cm
    u: np.ndarray  # (n_nodes, 3) displacement, cm
    newton_iters: int
    load_steps: int
    residual_norm: float
    wall_s: float


def newton(
    residual, tangent, x0: np.ndarray, opts: NewtonOptions, *, what: str = "Newton"
) -> tuple[np.ndarray, int, float]:
    """Full Newton with exact tangent and sparse LU. Returns (x, iterations, ||R||)."""
    x = x0.copy()
    r = residual(x)
    r0 = np.linalg.norm(r)
    tol = max(opts.abs_tol, opts.rel_tol * r0)
    hist = [r0]
    for it in range(opts.max_iter + 1):
        rn = np.linalg.norm(r)
        if not np.isfinite(rn):
            raise NewtonError(f"{what}: residual became non-finite at iteration {it} (history {hist})")
        if rn <= tol:
            return x, it, rn
        if it == opts.max_iter:
            break
        dx = spl.splu(tangent(x).tocsc()).solve(-r)
        x = x + dx
        r = residual(x)
        hist.append(float(np.linalg.norm(r)))
    raise NewtonError(
        f"{what} did not converge in {opts.max_iter} iterations: |R| went {hist[0]:.3e} -> {hist[-1]:.3e} "
        f"(tolerance {tol:.3e} dyn)"
    )


def solve_static(
    disc: Discretization,
    fields: CellFields,
    params: SolidParameters,
    *,
    load_steps: int = 2,
    opts: NewtonOptions = NewtonOptions(),
    max_cuts: int = 4,
) -> StaticResult:
    """Equilibrium u of the swollen fold under zero pressure.

    The swelling is applied in ``load_steps`` increments mu_k = 1 + (mu - 1) k / n
    (halving the increment up to ``max_cuts`` times when Newton fails). Raises
    :class:`NewtonError` naming the swelling level that could not be reached.
    """
    t0 = time.perf_counter()
    x = np.zeros(disc.dofmap.n_free)
    target = fields.mu
    start = np.ones_like(target)
    total_iters, steps_done = 0, 0
    frac, dfrac, cuts = 0.0, 1.0 / load_steps, 0
    rn = 0.0
    while frac < 1.0 - 1e-12:
        f_new = min(1.0, frac + dfrac)
        model = SolidModel(disc, fields.with_mu(start + (target - start) * f_new), params)
        try:
            xn, it, rn = newton(
                model.static_residual,
                model.static_tangent,
                x,
                opts,
                what=f"static solve at {100 * f_new:.1f}% swelling",
            )
        except NewtonError as exc:
            cuts += 1
            if cuts > max_cuts:
                raise NewtonError(f"static swollen equilibrium failed: {exc}") from exc
            dfrac /= 2
            log.info("static step cut to %.3g of the swelling increment", dfrac)
            continue
        x, frac = xn, f_new
        total_iters += it
        steps_done += 1
    return StaticResult(x, disc.dofmap.expand(x), total_iters, steps_done, float(rn), time.perf_counter() - t0)
