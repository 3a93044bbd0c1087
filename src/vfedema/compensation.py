"""Compensation (paper Sec. II A 2): the subglottal pressure that keeps the SPL of the
swollen fold at the unswollen target.

Newton-Raphson on g(p_sub) = p_rms(p_sub) - p_rms_target (matching the radiated RMS
pressure is matching the SPL). The first slope is a forward finite difference (step
``dp_fd``) unless a slope is passed in (from the previous tissue step); every further
step takes the secant slope to the nearest run, and once runs bracket the target the
regula-falsi root, so most tissue steps need one or two voicing runs.
:func:`compensate_parallel` does this with several runs per round, side by side;
:func:`compensate` is the same search with one run per round.

A voicing run that fails at a trial p_sub (an inverted element, Newton divergence)
reports p_rms = NaN, with the reason as its result. Trial points at or above the
lowest failing p_sub are then moved into the gap between it and the highest p_sub
that ran; once that gap is narrower than ``fail_gap_pa`` and the target still lies
above, the target is not reachable and the error says so.

Past the loudest p_sub, p_rms falls as p_sub rises (a swollen fold that stops closing).
The search then turns down to the rising branch, the one a speaker climbs by pushing harder; a maximum of p_rms below the target
is reported as such. Any run within the tolerance is accepted.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Any, Callable

log = logging.getLogger(__name__)


class CompensationError(RuntimeError):
    """Newton on p_sub did not converge; the message says how far it got."""


@dataclass(frozen=True)
class CompensationOptions:
    """dp_fd_pa: finite-difference step (Pa); tol_pa: tolerance on p_rms (Pa);
    max_iter: voicing runs allowed; psub bounds (Pa)."""

    dp_fd_pa: float = 10.0
    tol_pa: float = 1e-4
    max_iter: int = 10
    psub_min_pa: float = 50.0
    psub_max_pa: float = 3000.0
    workers: int = 0  # voicing runs per round in the tissue loop: 0 = one per core, 1 = serial
    fail_gap_pa: float = 5.0  # narrowest gap (Pa) searched below a p_sub whose voicing run fails

    def __post_init__(self):
        if not (self.dp_fd_pa > 0 and self.tol_pa > 0 and self.max_iter >= 1 and self.fail_gap_pa > 0):
            raise ValueError("compensation.dp_fd_pa, tol_pa, fail_gap_pa must be > 0 and max_iter >= 1")
        if not 0 < self.psub_min_pa < self.psub_max_pa:
            raise ValueError("compensation: need 0 < psub_min_pa < psub_max_pa")
        if self.workers < 0:
            raise ValueError(f"compensation.workers = {self.workers} must be >= 0 (0 = one per core)")


@dataclass
class CompensationResult:
    psub_pa: float
    result: Any  # the voicing result at psub_pa
    p_rms_pa: float
    slope_pa_per_pa: float  # d p_rms / d p_sub at the solution (secant)
    runs: int
    history: list = field(default_factory=list)  # (psub_pa, p_rms_pa)


class _Failures:
    """Trial p_sub values whose voicing run failed, and what to try instead."""

    def __init__(self, target_pa: float, gap_pa: float):
        self.target = target_pa
        self.gap = gap_pa
        self.runs: list[tuple[float, str]] = []

    def add(self, p: float, why) -> None:
        self.runs.append((p, str(why)))
        log.warning("compensation: the voicing run at p_sub %.6g Pa failed: %s", p, why)

    def n_runs(self, hist) -> int:
        """Voicing runs so far: those in the history and those that failed."""
        return len(hist) + len(self.runs)

    def lowest(self) -> float:
        return min(p for p, _ in self.runs) if self.runs else math.inf

    def error(self, hist, reason: str = "") -> "CompensationError":
        f_min = self.lowest()
        why = next(w for p, w in self.runs if p == f_min)
        good = [h for h in hist if h[0] < f_min]
        top = (
            f"the highest p_sub that runs, {max(good)[0]:.6g} Pa, gives p_rms {max(good)[1]:.6g} Pa"
            if good
            else "no p_sub ran"
        )
        return CompensationError(
            f"compensation: the target p_rms {self.target:.6g} Pa is not reachable{reason}: the voicing run fails "
            f"at p_sub = {f_min:.6g} Pa ({why}) and {top}; history {hist}, failed at {[p for p, _ in self.runs]}"
        )

    def fix(self, cands: list[float], hist) -> list[float]:
        """Candidates at or above the lowest failing p_sub moved into the gap below it."""
        f_min = self.lowest()
        bad = [c for c in cands if c >= f_min]
        if not bad:
            return cands
        good = [h[0] for h in hist if h[0] < f_min]
        if not good or f_min - max(good) < self.gap:
            raise self.error(hist)
        lo = max(good)
        inner = [lo + (f_min - lo) * (k + 1) / (len(bad) + 1) for k in range(len(bad))]
        return [c for c in cands if c < f_min] + inner


def compensate(
    evaluate: Callable[[float], tuple[float, Any]],
    target_pa: float,
    psub0_pa: float,
    opts: CompensationOptions = CompensationOptions(),
    slope0: float | None = None,
) -> CompensationResult:
    """Find p_sub (Pa) with |p_rms(p_sub) - target| <= tol, one voicing run at a time:
    :func:`compensate_parallel` with one run per round (a finite-difference run at
    p_sub + ``dp_fd`` first if no usable ``slope0`` is given, then secant steps).

    ``evaluate(psub_pa) -> (p_rms_pa, result)`` runs the voicing model.
    """
    return compensate_parallel(lambda ps: [evaluate(p) for p in ps], target_pa, psub0_pa, opts, slope0, width=1)


def _rising_bracket(below, above):
    """The tightest pair ((p_a, g_a) with g_a below the target, (p_b, g_b) above it)
    with p_a < p_b: the target crossed where p_rms rises with p_sub; or None."""
    pairs = [(a, b) for b in above for a in [max((h for h in below if h[0] < b[0]), default=None)] if a is not None]
    return min(pairs, key=lambda ab: ab[1][0] - ab[0][0]) if pairs else None


def _falling_at(run, hist) -> bool:
    """Whether p_rms falls as p_sub rises between ``run`` and its nearest run in p_sub."""
    others = [h for h in hist if h[0] != run[0]]
    if not others:
        return False
    q, gq = min(others, key=lambda h: abs(h[0] - run[0]))
    return (run[1] - gq) / (run[0] - q) <= 0


def compensate_parallel(
    evaluate_many: Callable[[list[float]], list[tuple[float, Any]]],
    target_pa: float,
    psub0_pa: float,
    opts: CompensationOptions = CompensationOptions(),
    slope0: float | None = None,
    spread_pa: float | None = None,
    width: int = 2,
) -> CompensationResult:
    """Find p_sub (Pa) with |p_rms(p_sub) - target| <= tol, ``width`` voicing runs per
    round, run side by side.

    Round 1 evaluates the guess and the guess + ``spread_pa`` (the expected error of
    the guess, e.g. the correction the last tissue step needed; the finite-difference
    step ``dp_fd`` if unknown); with ``width`` 1, the guess alone if ``slope0`` is
    usable, else the guess and the guess + ``dp_fd``. Once runs bracket the target on the rising branch (the
    lower p_sub below it), each round evaluates the regula-falsi root of the tightest
    such bracket plus points between it and the wider end of the bracket. Before that:
    the vertex of the parabola through the best run and its neighbours if p_rms turns
    there; steps down past the lowest run if p_rms falls as p_sub rises; else the Newton
    step from the best run (slope from its nearest run) plus points beyond it. Every
    p_rms comes from a voicing run at that p_sub, and the result is the run within
    ``tol_pa``. ``evaluate_many(ps) -> [(p_rms_pa, result), ...]``.
    """
    hist: list[tuple[float, float]] = []
    results: dict[float, Any] = {}
    lo, hi = opts.psub_min_pa, opts.psub_max_pa

    def clamp(p):
        return min(max(float(p), lo), hi)

    fails = _Failures(target_pa, opts.fail_gap_pa)

    def ev(ps):
        tried = set(results) | {p for p, _ in fails.runs}
        ps = [p for p in dict.fromkeys(clamp(p) for p in ps) if p not in tried]
        for p, (prms, res) in zip(ps, evaluate_many(ps)):
            if not math.isfinite(prms):
                fails.add(p, res)
                continue
            hist.append((p, prms))
            results[p] = res
            log.info("compensation: p_sub %.6g Pa -> p_rms %.6g Pa (target %.6g)", p, prms, target_pa)

    def best():
        return min(hist, key=lambda h: abs(h[1] - target_pa))

    spread = spread_pa if spread_pa is not None and math.isfinite(spread_pa) and abs(spread_pa) > 0 else opts.dp_fd_pa
    if abs(spread) < 1e-3 * opts.dp_fd_pa:
        spread = math.copysign(1e-3 * opts.dp_fd_pa, spread)
    p0 = clamp(psub0_pa)
    slope = slope0 if slope0 is not None and math.isfinite(slope0) and slope0 > 0 else None
    if width > 1:
        first = [p0 + spread * k / (width - 1) for k in range(width)]
    else:  # one run per round: a finite-difference run for the first slope if none is given
        first = [p0] if slope is not None else [p0, p0 + opts.dp_fd_pa]
    ev(first)
    if not hist:
        raise fails.error(hist, " from the first guesses")
    while abs(best()[1] - target_pa) > opts.tol_pa:
        if fails.n_runs(hist) >= opts.max_iter:
            if fails.runs:
                raise fails.error(hist, f" within {opts.max_iter} voicing runs")
            p, prms = best()
            raise CompensationError(
                f"compensation did not converge in {len(hist)} voicing runs: best p_sub = {p:.6g} Pa gives "
                f"p_rms {prms:.6g} Pa vs target {target_pa:.6g} Pa (|error| {abs(prms - target_pa):.3g} > "
                f"{opts.tol_pa} Pa); history {hist}"
            )
        below = [h for h in hist if h[1] < target_pa]
        above = [h for h in hist if h[1] > target_pa]
        bracket = _rising_bracket(below, above)
        p, prms = best()
        lower = [h for h in hist if h[0] < p]
        higher = [h for h in hist if h[0] > p]
        side = (lambda g: g <= prms) if prms < target_pa else (lambda g: g >= prms)
        if bracket is not None:
            # a bracket on the rising branch: its regula-falsi root, hedged toward the
            # wider side of the bracket
            (pa, ga), (pb, gb) = bracket
            root = pa + (target_pa - ga) * (pb - pa) / (gb - ga)
            wide = pb if pb - root > root - pa else pa
            cands = [root] + [root + (wide - root) * k / (2 * width) for k in range(1, width)]
        elif lower and higher and side(max(lower)[1]) and side(min(higher)[1]):
            # p_rms turns around between the best run's neighbours: the parabola through
            # the three runs estimates the extremum; try it unless it too misses the target
            (x0, y0), (x2, y2) = max(lower), min(higher)
            den = (x0 - p) * (x0 - x2) * (p - x2)
            A = (x2 * (prms - y0) + p * (y0 - y2) + x0 * (y2 - prms)) / den
            B = (x2 * x2 * (y0 - prms) + p * p * (y2 - y0) + x0 * x0 * (prms - y2)) / den
            xv = -B / (2 * A) if A != 0 else p
            yv = prms + A * (xv * xv - p * p) + B * (xv - p)
            reach = yv >= target_pa - opts.tol_pa if prms < target_pa else yv <= target_pa + opts.tol_pa
            if not reach or not x0 < xv < x2 or clamp(xv) in results:
                kind = "maximum" if prms < target_pa else "minimum"
                raise CompensationError(
                    f"compensation: the target p_rms {target_pa:.6g} Pa is not reachable by p_sub: p_rms has a "
                    f"local {kind} of about {yv:.6g} Pa near p_sub = {xv:.6g} Pa (runs at {x0:.6g}, {p:.6g}, "
                    f"{x2:.6g} Pa); history {hist}"
                )
            cands = [xv] + [xv + (x2 - xv) * k / (2 * width) for k in range(1, width)]
        elif (below and above) or _falling_at((p, prms), hist):
            # past the loudest p_sub: the runs cross the target only where p_rms falls as
            # p_sub rises, or it falls next to the best run. The root a speaker reaches
            # by pushing harder lies on the rising branch, below every run so far.
            # Steps down grow with the span searched so far (a bracket in few rounds).
            ps = sorted(h[0] for h in hist)
            if ps[0] <= lo:
                raise CompensationError(
                    f"compensation: p_rms falls as p_sub rises down to the lower bound {lo:.6g} Pa, so the target "
                    f"p_rms {target_pa:.6g} Pa is not reachable on a rising branch; history {hist}"
                )
            d = max(opts.dp_fd_pa, ps[-1] - ps[0])
            cands = [max(lo, ps[0] - d * k) for k in range(1, width + 1)]
        else:
            # Newton from the best run with the slope to its nearest neighbour in p_sub
            # (rising there), or the given slope if it is the only run
            others = [h for h in hist if h[0] != p]
            if others:
                q, gq = min(others, key=lambda h: abs(h[0] - p))
                slope = (prms - gq) / (p - q)
            if slope is None or not slope > 0:
                raise CompensationError(
                    f"compensation: SPL does not increase with p_sub near {p:.6g} Pa (slope {slope}); history {hist}"
                )
            step = -(prms - target_pa) / slope
            root = p + step
            cands = [root] + [root + 0.1 * step * k for k in range(1, width)]
        if fails.runs:
            cands = fails.fix(cands, hist)
        n_before = fails.n_runs(hist)
        ev(cands)
        if fails.n_runs(hist) == n_before:
            raise CompensationError(f"compensation: no new p_sub to try (stuck at the bounds?); history {hist}")
    p, prms = best()
    # slope at the solution from the two runs nearest to it
    near = sorted(hist, key=lambda h: abs(h[0] - p))[:2]
    if len(near) == 2 and near[1][0] != near[0][0]:
        s_ = (near[1][1] - near[0][1]) / (near[1][0] - near[0][0])
        slope = s_ if s_ > 0 else slope
    return CompensationResult(p, results[p], prms, slope if slope is not None else math.nan, fails.n_runs(hist), hist)
