"""Whole glottal cycles of a voicing run: where each cycle begins, the
integrals of the run's outputs over each cycle, when cycle follows cycle unchanged
(settled), and the average over a whole number of settled cycles.

The paper averages the damage (eqs. 7-8) over the latter half of a fixed 0.4096 s run
from rest. That window holds a fractional number of cycles (at F0 = 156 Hz, 31.95), so
its average depends on where it ends, and a run from rest spends most of its time
getting to the limit cycle. Here, instead:

* **cycle boundaries** are the upward crossings of the total glottal flow Q (cm^3/s)
  through the middle of its range over the last 1.5 periods, with hysteresis (the flow
  must have fallen a fifth of that range below the middle since the last boundary, and
  a third of a period must have passed) and linear interpolation between samples
  (:class:`CycleDetector`);
* **cycle integrals** of the per-sample outputs (the damage fields, the contact
  pressure, Q) by the trapezoid rule, split at the interpolated boundary, and of
  (dQ/dt)^2, whose root mean is proportional to the radiated p_rms (eq. 9:
  p = rho/(2 pi r) dQ/dt) (:class:`CycleIntegrals`);
* **settled**, by one of two rules:

  - ``"voice"`` (:class:`VoiceSettling`; tissue runs): the transient is over once
    the means of period, mean flow and RMS dQ/dt over two consecutive blocks of
    ``VOICE_BLOCK`` cycles agree within ``tol``; the average is over
    ``n_periods`` cycles from the first cycle of those blocks;
  - ``"repeat"`` (:class:`Settling`; the finite differences of the growth-rate
    analysis and the growth modes): the last ``pairs`` cycles each agree within
    ``tol`` (relative) with the cycle P before them, in period, mean flow, RMS dQ/dt
    and both damage fields (relative L2), for the smallest such repeat P of the
    motion (1 for a motion that repeats every glottal cycle; the paper's fold
    repeats its damage every 9); the average is over whole repeats, at least
    ``n_periods`` cycles, from the earliest of the settled comparisons;

* the **average** is the sum of the window's integrals over the sum of its
  durations, exact for any function periodic in the detected period.

Why the voice rule: on the swollen paper fold the per-cell damage does not settle to
a repeat in a few cycles, and waiting for one is most of a run's cost. The cells under
the contact (0.2% of the volume) ring with the impact and lock onto F0 at ratios that
change with the swelling, and some states beat: at one tissue step of
``paper-vd-fast`` the volume-weighted damage of single cycles swings by +-8% with a
period of about 30 cycles. That is the motion, not a transient, and no window
shorter than the beat averages it out. The transient of a warm start shows in the
voice measures, as an alternating (period-2) decay of about 1% in period and RMS
dQ/dt; blocks of an even number of cycles cancel the alternation. Measured on five
tissue steps of ``paper-vd-fast`` (warm starts, 61-cycle runs, against the mean of
cycles 20-60), voice rule (tol 1e-3, 20 cycles) against repeat rule (tol 0.02, 10
cycles): runs of 22-28 cycles against 20-60; damage off by 0.24-0.80% (volume-weighted
L2; 0.6-1.8% plain) against 0.06-0.42%, and 2.8% against 8.2% in the beating state;
RMS dQ/dt (the radiated p_rms) within 0.03% for both. A run reports the change of
the damage between its window's halves (``damage_halves_change``), the noise of its
mean.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np
from numba import njit

# slowest voice expected without a hint of the period (Hz): the detector's first window
F_MIN_HZ = 50.0
HYSTERESIS = 0.2  # fraction of the flow's range it must fall below the middle to re-arm
REFRACTORY = 0.3  # no boundary sooner than this fraction of the last period after one
MIN_AC_RATIO = 1e-3  # a range below this fraction of the mean flow is no oscillation


class CycleDetector:
    """Upward crossings of a sampled signal (the total flow) through the middle of its
    range over a trailing window of 1.5 periods (``period_s``, a hint from an earlier
    run, else 1/``F_MIN_HZ``), after the signal has fallen ``HYSTERESIS`` of
    that range below the middle at least ``REFRACTORY`` periods after the last
    boundary. The window and the period follow the measured period."""

    def __init__(self, dt: float, period_s: float | None = None):
        self.dt = float(dt)
        self.known = bool(period_s and period_s > 0)  # a period measured or given
        self.period = float(period_s) if self.known else 1.0 / F_MIN_HZ
        self.buf: deque[float] = deque(maxlen=self._window())
        self.armed = False
        self.prev: float | None = None
        self.last_crossing: float | None = None  # sample position (fractional)
        self.n = 0  # samples seen

    def _window(self) -> int:
        return max(8, int(np.ceil(1.5 * self.period / self.dt)))

    def push(self, x: float) -> float | None:
        """Add the next sample; the fractional sample position (n - 1 + theta, theta in
        (0, 1]) of a boundary between the previous sample and this one, or None."""
        x = float(x)
        self.buf.append(x)
        self.n += 1
        prev, self.prev = self.prev, x
        if prev is None or len(self.buf) < 0.66 * self.buf.maxlen:
            return None
        hi, lo = max(self.buf), min(self.buf)
        span = hi - lo
        if not span > MIN_AC_RATIO * max(abs(0.5 * (hi + lo)), 1e-300):
            self.armed = False
            return None
        mid = 0.5 * (hi + lo)
        since = self.n - 1 - self.last_crossing if self.last_crossing is not None else np.inf
        if x < mid - HYSTERESIS * span and (not self.known or since * self.dt > REFRACTORY * self.period):
            self.armed = True
            return None
        if not (self.armed and x >= mid and prev < mid):
            return None
        self.armed = False
        theta = (mid - prev) / (x - prev)
        pos = self.n - 2 + min(max(theta, 1e-9), 1.0)
        if self.last_crossing is not None:
            self.period, self.known = (pos - self.last_crossing) * self.dt, True
            if self.buf.maxlen != self._window():
                self.buf = deque(self.buf, maxlen=self._window())
        self.last_crossing = pos
        return pos


@dataclass
class Cycle:
    """One cycle: start and end (s), the integrals over it of the stacked per-sample
    values (``integral``, units of the values times s) and of (dQ/dt)^2."""

    t0: float
    t1: float
    integral: np.ndarray
    dq2: float

    @property
    def duration(self) -> float:
        return self.t1 - self.t0

    def mean(self) -> np.ndarray:
        return self.integral / self.duration


@njit(cache=True)
def _trapezoid_into(acc, c, a, b):
    """acc += c (a + b), in place (one trapezoid of the stacked values)."""
    for k in range(acc.size):
        acc[k] += c * (a[k] + b[k])


class CycleIntegrals:
    """Integrals of a stacked per-sample vector (and of (dQ/dt)^2) between cycle
    boundaries; ``add(t, values, q, boundary)`` takes each sample after the first,
    ``boundary`` the fractional position within the interval just ended (or None)."""

    def __init__(self, t: float, values: np.ndarray, q: float, dt: float):
        self.dt = float(dt)
        self.prev_t, self.prev_v, self.prev_q = float(t), np.array(values, dtype=float), float(q)
        self.acc = np.zeros_like(self.prev_v)
        self.acc_dq2 = 0.0
        self.t_start: float | None = None  # None: before the first boundary
        self.cycles: list[Cycle] = []

    def add(self, t: float, values: np.ndarray, q: float, theta: float | None) -> Cycle | None:
        """The cycle closed by this interval's boundary, if any."""
        v = np.asarray(values, dtype=float)
        h = t - self.prev_t
        slope2 = ((q - self.prev_q) / h) ** 2
        closed = None
        if theta is None:
            _trapezoid_into(self.acc, 0.5 * h, self.prev_v, v)
            self.acc_dq2 += h * slope2
        else:
            vb = self.prev_v + theta * (v - self.prev_v)
            tb = self.prev_t + theta * h
            self.acc += 0.5 * theta * h * (self.prev_v + vb)
            self.acc_dq2 += theta * h * slope2
            if self.t_start is not None:
                closed = Cycle(self.t_start, tb, self.acc.copy(), self.acc_dq2)
                self.cycles.append(closed)
            self.t_start = tb
            self.acc = 0.5 * (1.0 - theta) * h * (vb + v)
            self.acc_dq2 = (1.0 - theta) * h * slope2
        self.prev_t, self.prev_v, self.prev_q = float(t), v, float(q)
        return closed


def relative_change(a: np.ndarray, b: np.ndarray, weights: np.ndarray | None = None) -> float:
    """||a - b|| / ||b|| (0 if both are zero), in the L2 norm weighted by ``weights``
    (e.g. the cell volumes) if given."""
    a, b = np.asarray(a), np.asarray(b)
    if weights is None:
        nb, d = float(np.linalg.norm(b)), float(np.linalg.norm(a - b))
    else:
        nb, d = float(np.sqrt(np.sum(weights * b * b))), float(np.sqrt(np.sum(weights * (a - b) ** 2)))
    return d / nb if nb > 0 else (0.0 if d == 0 else np.inf)


def voice_measures(cycles: list[Cycle], q_index: int) -> tuple[float, float, float]:
    """(mean period in s, mean flow, RMS dQ/dt) over whole ``cycles``; Q at ``q_index``
    of the stacked values."""
    total = sum(c.duration for c in cycles)
    q = sum(c.integral[q_index] for c in cycles) / total
    return total / len(cycles), float(q), float(np.sqrt(sum(c.dq2 for c in cycles) / total))


def voice_change(first: list[Cycle], second: list[Cycle], q_index: int) -> float:
    """The largest relative change of period, mean flow and RMS dQ/dt
    (:func:`voice_measures`) from the cycles ``first`` to the cycles ``second``."""
    (pa, qa, ra), (pb, qb, rb) = voice_measures(first, q_index), voice_measures(second, q_index)
    return max(abs(pb - pa) / pa, abs(qb - qa) / max(abs(qa), 1e-300), abs(rb - ra) / max(ra, 1e-300))


MAX_LAG = 32  # longest repeat (in glottal cycles) of the motion that is looked for


@dataclass
class Settling:
    """Whether the cycles so far have settled and which of them to average.

    The motion may repeat only every few glottal cycles: the paper's unswollen fold
    repeats its per-cell damage every 9 cycles (consecutive cycles differ by ~10% in
    L2, cycles 9 apart by 0.1%), while period, flow and p_rms repeat every cycle. So
    each new cycle k is compared with cycle k - P for P = 1 ... ``MAX_LAG``, in
    period, mean flow, RMS dQ/dt and the damage fields (``fields``: slices of the
    stacked vector, relative L2; ``q_index``: the position of Q in it). Settled at
    the smallest repeat P for which the last ``pairs`` cycles all change by at most
    ``tol`` from P cycles before; the average then starts at the earliest cycle of
    those comparisons and takes the smallest multiple of P cycles that is at least
    ``n_periods``."""

    tol: float
    pairs: int
    n_periods: int
    fields: tuple[slice, ...]
    q_index: int
    start: int | None = None  # index of the first averaged cycle, once settled
    repeat: int | None = None  # cycles per repeat of the motion, once settled
    length: int | None = None  # cycles averaged, once settled
    by_lag: dict[int, list[float]] = field(default_factory=dict)  # cycle k -> its change at lag P (index P - 1)

    @property
    def changes(self) -> list[float]:
        """Each cycle's smallest change over the lags (cycles 1, 2, ...)."""
        return [min(self.by_lag[k]) for k in sorted(self.by_lag)]

    def change(self, a: Cycle, b: Cycle) -> float:
        """The largest relative change from cycle ``b`` to a later one, ``a``."""
        ma, mb = a.mean(), b.mean()
        return max([voice_change([b], [a], self.q_index), *(relative_change(ma[s], mb[s]) for s in self.fields)])

    def update(self, cycles: list[Cycle]) -> None:
        """Take the newest cycle into account: its changes from the cycles 1 ...
        ``MAX_LAG`` before it, computed once (``by_lag``), then the search for the
        smallest repeat over the last ``pairs`` cycles."""
        k = len(cycles) - 1
        if self.start is not None or k < 1:
            return
        row = [self.change(cycles[k], cycles[k - P]) for P in range(1, min(MAX_LAG, k) + 1)]
        self.by_lag[k] = row
        for P in range(1, len(row) + 1):
            if k - P - self.pairs + 1 < 0:
                break
            if all(self.by_lag[j][P - 1] <= self.tol for j in range(k - self.pairs + 1, k + 1)):
                self.repeat, self.start = P, k - self.pairs + 1 - P
                self.length = P * -(-self.n_periods // P)
                return

    def complete(self, cycles: list[Cycle]) -> bool:
        """Whether the settled cycles to average are all in."""
        return self.start is not None and len(cycles) - self.start >= self.length

    def window(self, cycles: list[Cycle]) -> list[Cycle]:
        return cycles[self.start : self.start + self.length] if self.start is not None else []


def cycle_average(cycles: list[Cycle]) -> tuple[np.ndarray, float, float, float]:
    """(mean of the stacked values, RMS dQ/dt (units of Q per s), start, end (s)) over
    whole cycles: their integrals summed over their durations summed."""
    total = sum(c.duration for c in cycles)
    mean = sum(c.integral for c in cycles) / total
    return mean, float(np.sqrt(sum(c.dq2 for c in cycles) / total)), cycles[0].t0, cycles[-1].t1


VOICE_BLOCK = 4  # cycles per block of the voice rule (even: cancels a period-2 alternation)


@dataclass
class VoiceSettling:
    """Settled once the means of the period, the mean flow (``q_index``: the position
    of Q in the stacked values) and the RMS dQ/dt over the last two blocks of
    ``VOICE_BLOCK`` cycles agree within ``tol`` (relative); the window is then the
    ``n_periods`` cycles from the first cycle of those blocks. Same interface as
    :class:`Settling` (``start``, ``repeat``, ``length``, ``changes``, ``update``,
    ``complete``, ``window``). ``halves_change(cycles)``: the change of the damage
    fields (``fields``, slices of the stacked values; L2 weighted by ``weights``, the
    cell volumes in cm^3, or plain with None) between the window's halves, the noise
    of its mean."""

    tol: float
    n_periods: int
    fields: tuple[slice, ...]
    q_index: int
    weights: np.ndarray | None = None
    start: int | None = None  # index of the first averaged cycle, once settled
    repeat: int | None = None  # not used by this rule (no repeat is looked for)
    length: int | None = None  # cycles averaged, once settled
    by_cycle: dict[int, float] = field(default_factory=dict)  # cycle k -> change of the blocks ending at it

    @property
    def changes(self) -> list[float]:
        return [self.by_cycle[k] for k in sorted(self.by_cycle)]

    def update(self, cycles: list[Cycle]) -> None:
        """Take the newest cycle into account: the change between the last two blocks."""
        n, b = len(cycles), VOICE_BLOCK
        if self.start is not None or n < 2 * b:
            return
        c = voice_change(cycles[n - 2 * b : n - b], cycles[n - b :], self.q_index)
        self.by_cycle[n - 1] = c
        if c <= self.tol:
            self.start, self.length = n - 2 * b, self.n_periods

    def complete(self, cycles: list[Cycle]) -> bool:
        return self.start is not None and len(cycles) - self.start >= self.length

    def window(self, cycles: list[Cycle]) -> list[Cycle]:
        return cycles[self.start : self.start + self.length] if self.start is not None else []

    def halves_change(self, cycles: list[Cycle]) -> float:
        """The largest change of the damage fields between the window's halves (NaN
        with fewer than 2 cycles in it)."""
        w = self.window(cycles)
        if len(w) < 2:
            return float("nan")
        (ma, *_), (mb, *_) = cycle_average(w[: len(w) // 2]), cycle_average(w[len(w) // 2 :])
        return max(relative_change(mb[s], ma[s], self.weights) for s in self.fields)
