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
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from ..errors import UserError
from .settings import CompensationOptions

log = logging.getLogger(__name__)


# after_round(history [(p_sub_pa, p_rms_pa)], results by p_sub, voicing runs spent)
AfterRound = Callable[[list, dict, int], None]


class CompensationError(UserError, RuntimeError):
    """Newton on p_sub did not converge; the message says how far it got."""


@dataclass
class CompensationResult:
    psub_pa: float
    result: Any  # the voicing result at psub_pa
    p_rms_pa: float
    slope_pa_per_pa: float  # d p_rms / d p_sub at the solution (secant)
    runs: int
    history: list = field(default_factory=list)  # (psub_pa, p_rms_pa)
    tried: list = field(default_factory=list)  # the results of the runs in ``history``, in its order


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

    def error(self, hist, reason: str = "") -> CompensationError:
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
    after_round: AfterRound | None = None,
) -> CompensationResult:
    """Find p_sub (Pa) with ``|p_rms(p_sub) - target| <= tol``, one voicing run at a time:
    :func:`compensate_parallel` with one run per round (a finite-difference run at
    p_sub + ``dp_fd`` first if no usable ``slope0`` is given, then secant steps).

    ``evaluate(psub_pa) -> (p_rms_pa, result)`` runs the voicing model.
    """
    return compensate_parallel(
        lambda ps: [evaluate(p) for p in ps], target_pa, psub0_pa, opts, slope0, width=1, after_round=after_round
    )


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


def proportional_slope(psub_pa: float, p_rms_pa: float) -> float:
    """The first slope d p_rms / d p_sub (Pa/Pa) of ``compensation.first_slope =
    "proportional"``: p_rms / p_sub, as if p_rms grew in proportion to p_sub. On the
    paper fold at 400 Pa the measured elasticity (d ln p_rms / d ln p_sub) is 1.13, so
    the first Newton step lands within 13% of the remaining miss: at the first tissue
    step of ``paper-vd-slow`` (p_rms 2.5% low) 6e-5 Pa from the target against 2.1e-4
    Pa for the finite-difference run at +10 Pa, one run fewer."""
    return p_rms_pa / psub_pa


def _first_round(p0: float, spread: float, slope: float | None, width: int, dp_fd: float) -> list[float]:
    """Round 1's trial p_sub values: the guess ``p0`` and ``width - 1`` points spread
    evenly up to ``p0 + spread``; with ``width`` 1, the guess alone if a ``slope`` is
    known, else the guess and a finite-difference run at ``p0 + dp_fd``."""
    if width > 1:
        return [p0 + spread * k / (width - 1) for k in range(width)]
    return [p0] if slope is not None else [p0, p0 + dp_fd]


def _spread(spread_pa: float | None, dp_fd: float) -> float:
    """The spread of round 1: ``spread_pa`` if finite and nonzero (else ``dp_fd``), at
    least 1e-3 ``dp_fd`` in size, keeping its sign."""
    spread = spread_pa if spread_pa is not None and math.isfinite(spread_pa) and abs(spread_pa) > 0 else dp_fd
    if abs(spread) < 1e-3 * dp_fd:
        spread = math.copysign(1e-3 * dp_fd, spread)
    return spread


def _usable_slope(slope: float | None) -> float | None:
    """A given slope if finite and positive (p_rms rising with p_sub), else None."""
    return slope if slope is not None and math.isfinite(slope) and slope > 0 else None


def _bracket_candidates(bracket, target: float, width: int) -> list[float]:
    """The regula-falsi root of a rising ``bracket`` ((p_a, g_a), (p_b, g_b)), then
    ``width - 1`` points from it toward the wider end of the bracket (hedges)."""
    (pa, ga), (pb, gb) = bracket
    root = pa + (target - ga) * (pb - pa) / (gb - ga)
    wide = pb if pb - root > root - pa else pa
    return [root] + [root + (wide - root) * k / (2 * width) for k in range(1, width)]


def _turns_at(best, lower, higher, target: float) -> bool:
    """Whether p_rms turns around at the ``best`` run: its nearest runs below and above
    in p_sub (from ``lower``, ``higher``) both lie farther from the ``target`` on the same
    side as it."""
    if not (lower and higher):
        return False
    prms = best[1]
    side = (lambda g: g <= prms) if prms < target else (lambda g: g >= prms)
    return side(max(lower)[1]) and side(min(higher)[1])


def _parabola_vertex(left, mid, right) -> tuple[float, float]:
    """(x, y) of the extremum of the parabola through three runs (p_sub, p_rms) with
    distinct p_sub; the middle point's x if the three lie on a line."""
    (x0, y0), (p, prms), (x2, y2) = left, mid, right
    den = (x0 - p) * (x0 - x2) * (p - x2)
    A = (x2 * (prms - y0) + p * (y0 - y2) + x0 * (y2 - prms)) / den
    B = (x2 * x2 * (y0 - prms) + p * p * (y2 - y0) + x0 * x0 * (prms - y2)) / den
    xv = -B / (2 * A) if A != 0 else p
    yv = prms + A * (xv * xv - p * p) + B * (xv - p)
    return xv, yv


def _turning_candidates(best, left, right, target: float, tol: float, width: int, tried, hist) -> list[float]:
    """p_rms turns around between the best run's neighbours ``left`` and ``right``: the
    vertex of the parabola through the three runs, then points from it toward
    ``right``. Raises :class:`CompensationError` if the vertex too misses the target
    (by more than ``tol``), lies outside the neighbours or was ``tried`` already."""
    xv, yv = _parabola_vertex(left, best, right)
    p, prms = best
    reach = yv >= target - tol if prms < target else yv <= target + tol
    if not reach or not left[0] < xv < right[0] or tried(xv):
        kind = "maximum" if prms < target else "minimum"
        raise CompensationError(
            f"compensation: the target p_rms {target:.6g} Pa is not reachable by p_sub: p_rms has a "
            f"local {kind} of about {yv:.6g} Pa near p_sub = {xv:.6g} Pa (runs at {left[0]:.6g}, {p:.6g}, "
            f"{right[0]:.6g} Pa); history {hist}"
        )
    return [xv] + [xv + (right[0] - xv) * k / (2 * width) for k in range(1, width)]


def _falling_candidates(hist, target: float, lo: float, dp_fd: float, width: int) -> list[float]:
    """Past the loudest p_sub (p_rms falls as p_sub rises): ``width`` steps down from the
    lowest run, of the span searched so far (at least ``dp_fd``) each, not below ``lo``.
    Raises :class:`CompensationError` if the lowest run is at ``lo`` already."""
    ps = sorted(h[0] for h in hist)
    if ps[0] <= lo:
        raise CompensationError(
            f"compensation: p_rms falls as p_sub rises down to the lower bound {lo:.6g} Pa, so the target "
            f"p_rms {target:.6g} Pa is not reachable on a rising branch; history {hist}"
        )
    d = max(dp_fd, ps[-1] - ps[0])
    return [max(lo, ps[0] - d * k) for k in range(1, width + 1)]


def _newton_candidates(best, hist, target: float, slope: float | None, width: int) -> tuple[list[float], float]:
    """The Newton step from the ``best`` run, with the secant slope to its nearest run
    in p_sub (``slope`` if it is the only run), then points 0.1, 0.2, ... steps beyond;
    and the slope used. Raises :class:`CompensationError` unless the slope is > 0."""
    p, prms = best
    others = [h for h in hist if h[0] != p]
    if others:
        q, gq = min(others, key=lambda h: abs(h[0] - p))
        slope = (prms - gq) / (p - q)
    if slope is None or not slope > 0:
        raise CompensationError(
            f"compensation: SPL does not increase with p_sub near {p:.6g} Pa (slope {slope}); history {hist}"
        )
    step = -(prms - target) / slope
    root = p + step
    return [root] + [root + 0.1 * step * k for k in range(1, width)], slope


def _final_slope(hist, p: float, slope: float | None) -> float:
    """d p_rms / d p_sub at the solution ``p``: the secant of the two runs nearest to it
    if positive, else ``slope`` (NaN if None)."""
    near = sorted(hist, key=lambda h: abs(h[0] - p))[:2]
    if len(near) == 2 and near[1][0] != near[0][0]:
        s_ = (near[1][1] - near[0][1]) / (near[1][0] - near[0][0])
        slope = s_ if s_ > 0 else slope
    return slope if slope is not None else math.nan


class _Runs:
    """The voicing runs of one compensation: the history (p_sub, p_rms) of those that
    ran, their results and the failures; trial p_sub values are clamped to the bounds
    and each is run once."""

    def __init__(self, evaluate_many, target_pa: float, opts: CompensationOptions):
        self.evaluate_many = evaluate_many
        self.target = target_pa
        self.opts = opts
        self.hist: list[tuple[float, float]] = []
        self.results: dict[float, Any] = {}
        self.fails = _Failures(target_pa, opts.fail_gap_pa)

    def clamp(self, p) -> float:
        return min(max(float(p), self.opts.psub_min_pa), self.opts.psub_max_pa)

    def n(self) -> int:
        return self.fails.n_runs(self.hist)

    def run(self, ps) -> None:
        """Runs the clamped ``ps`` not tried before, in one call of ``evaluate_many``."""
        tried = set(self.results) | {p for p, _ in self.fails.runs}
        ps = [p for p in dict.fromkeys(self.clamp(p) for p in ps) if p not in tried]
        for p, (prms, res) in zip(ps, self.evaluate_many(ps)):
            if not math.isfinite(prms):
                self.fails.add(p, res)
                continue
            self.hist.append((p, prms))
            self.results[p] = res
            log.info("compensation: p_sub %.6g Pa -> p_rms %.6g Pa (target %.6g)", p, prms, self.target)

    def ran(self, p: float) -> bool:
        """Whether the clamped ``p`` has a result."""
        return self.clamp(p) in self.results

    def best(self) -> tuple[float, float]:
        return min(self.hist, key=lambda h: abs(h[1] - self.target))

    def converged(self) -> bool:
        return abs(self.best()[1] - self.target) <= self.opts.tol_pa

    def check_budget(self) -> None:
        """Raises :class:`CompensationError` once ``max_iter`` voicing runs are spent."""
        if self.n() < self.opts.max_iter:
            return
        if self.fails.runs:
            raise self.fails.error(self.hist, f" within {self.opts.max_iter} voicing runs")
        p, prms = self.best()
        raise CompensationError(
            f"compensation did not converge in {len(self.hist)} voicing runs: best p_sub = {p:.6g} Pa gives "
            f"p_rms {prms:.6g} Pa vs target {self.target:.6g} Pa (|error| {abs(prms - self.target):.3g} > "
            f"{self.opts.tol_pa} Pa); history {self.hist}"
        )


def _next_candidates(runs: _Runs, slope: float | None, width: int) -> tuple[list[float], float | None]:
    """The next round's trial p_sub values (before clamping and moving off failures),
    and the slope carried on: a rising bracket's root, else the parabola's vertex where
    p_rms turns, else steps down past the loudest p_sub, else the Newton step."""
    hist, target, opts = runs.hist, runs.target, runs.opts
    below = [h for h in hist if h[1] < target]
    above = [h for h in hist if h[1] > target]
    bracket = _rising_bracket(below, above)
    best = runs.best()
    lower = [h for h in hist if h[0] < best[0]]
    higher = [h for h in hist if h[0] > best[0]]
    if bracket is not None:
        return _bracket_candidates(bracket, target, width), slope
    if _turns_at(best, lower, higher, target):
        return _turning_candidates(best, max(lower), min(higher), target, opts.tol_pa, width, runs.ran, hist), slope
    if (below and above) or _falling_at(best, hist):
        # past the loudest p_sub: the runs cross the target only where p_rms falls as
        # p_sub rises, or it falls next to the best run. The root a speaker reaches by
        # pushing harder lies on the rising branch, below every run so far.
        return _falling_candidates(hist, target, opts.psub_min_pa, opts.dp_fd_pa, width), slope
    return _newton_candidates(best, hist, target, slope, width)


def compensate_parallel(
    evaluate_many: Callable[[list[float]], list[tuple[float, Any]]],
    target_pa: float,
    psub0_pa: float,
    opts: CompensationOptions = CompensationOptions(),
    slope0: float | None = None,
    spread_pa: float | None = None,
    width: int = 2,
    after_round: AfterRound | None = None,
) -> CompensationResult:
    """Find p_sub (Pa) with ``|p_rms(p_sub) - target| <= tol``, ``width`` voicing runs per
    round, run side by side.

    Round 1 evaluates the guess and the guess + ``spread_pa`` (the expected error of
    the guess, e.g. the correction the last tissue step needed; the finite-difference
    step ``dp_fd`` if unknown); with ``width`` 1, the guess alone if ``slope0`` is
    usable, else the guess and the guess + ``dp_fd`` (``first_slope = "difference"``,
    the reference code's) or the guess alone, whose Newton step then takes
    :func:`proportional_slope` (``"proportional"``). Once runs bracket the target on the rising branch (the
    lower p_sub below it), each round evaluates the regula-falsi root of the tightest
    such bracket plus points between it and the wider end of the bracket. Before that:
    the vertex of the parabola through the best run and its neighbours if p_rms turns
    there; steps down past the lowest run if p_rms falls as p_sub rises; else the Newton
    step from the best run (slope from its nearest run) plus points beyond it. Every
    p_rms comes from a voicing run at that p_sub, and the result is the run within
    ``tol_pa``. ``evaluate_many(ps) -> [(p_rms_pa, result), ...]``.

    ``after_round(hist, results, runs)``, if given, is called after every round that
    did not converge, with the history (p_sub, p_rms) in Pa, the results by p_sub and
    the voicing runs spent; it may stop the search by raising (a tissue step that
    its first round shows too long: :mod:`.loop`).
    """
    runs = _Runs(evaluate_many, target_pa, opts)
    slope = _usable_slope(slope0)
    p0 = runs.clamp(psub0_pa)
    if slope is None and width == 1 and opts.first_slope == "proportional":
        runs.run([p0])
        slope = _usable_slope(proportional_slope(*runs.hist[0])) if runs.hist else None
    else:
        runs.run(_first_round(p0, _spread(spread_pa, opts.dp_fd_pa), slope, width, opts.dp_fd_pa))
    if not runs.hist:
        raise runs.fails.error(runs.hist, " from the first guesses")
    while not runs.converged():
        if after_round is not None:
            after_round(list(runs.hist), dict(runs.results), runs.n())
        runs.check_budget()
        cands, slope = _next_candidates(runs, slope, width)
        if runs.fails.runs:
            cands = runs.fails.fix(cands, runs.hist)
        n_before = runs.n()
        runs.run(cands)
        if runs.n() == n_before:
            raise CompensationError(f"compensation: no new p_sub to try (stuck at the bounds?); history {runs.hist}")
    p, prms = runs.best()
    tried = [runs.results[h[0]] for h in runs.hist]
    return CompensationResult(p, runs.results[p], prms, _final_slope(runs.hist, p, slope), runs.n(), runs.hist, tried)
