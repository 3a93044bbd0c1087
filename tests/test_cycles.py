"""Whole glottal cycles (issue 14): period detection on synthetic flows, whole-period
averages, settling, and the periods protocol of a real (coarse) voicing run."""

import numpy as np
import pytest

from vfedema.voicing.cycles import (
    VOICE_BLOCK,
    CycleDetector,
    CycleIntegrals,
    Settling,
    VoiceSettling,
    cycle_average,
)

DT = 5e-5


def glottal_like(t, f0):
    """A pulse train like a glottal flow (cm^3/s): closed part, then a skewed pulse."""
    phase = np.mod(np.cumsum(np.broadcast_to(f0, t.shape)) * DT, 1.0) if np.ndim(f0) else np.mod(f0 * t, 1.0)
    pulse = np.where(phase < 0.6, np.sin(np.pi * phase / 0.6) ** 2 * (1 + 0.5 * phase), 0.0)
    return 20.0 + 300.0 * pulse


def boundaries(signal, period_hint=None):
    det = CycleDetector(DT, period_hint)
    return np.array([p for p in (det.push(x) for x in signal) if p is not None]), det


@pytest.mark.parametrize("f0", [156.0, 97.3, 311.0])
def test_period_of_a_clean_signal(f0):
    t = np.arange(8192) * DT
    pos, det = boundaries(glottal_like(t, f0))
    periods = np.diff(pos) * DT
    np.testing.assert_allclose(periods, 1 / f0, rtol=2e-3)
    assert det.period == pytest.approx(1 / f0, rel=2e-3)


def test_period_of_a_noisy_signal():
    """5% noise (of the flow's range) on every sample: no spurious boundaries (the
    hysteresis), and the mean period within 0.5%."""
    rng = np.random.default_rng(0)
    t = np.arange(8192) * DT
    q = glottal_like(t, 156.0) + rng.normal(0.0, 15.0, t.size)
    pos, _ = boundaries(q)
    periods = np.diff(pos) * DT
    assert periods.size == pytest.approx(156 * 8192 * DT - 2, abs=2)
    assert periods.mean() == pytest.approx(1 / 156.0, rel=5e-3)
    assert np.all(np.abs(periods * 156.0 - 1) < 0.1)


def test_period_follows_a_drifting_f0():
    """F0 gliding from 120 to 200 Hz over 0.4 s: each detected period matches the
    instantaneous F0 at its middle within 1%."""
    t = np.arange(8192) * DT
    f = 120.0 + 80.0 * t / t[-1]
    pos, _ = boundaries(glottal_like(t, f))
    mids = 0.5 * (pos[1:] + pos[:-1])
    f_mid = 120.0 + 80.0 * mids * DT / t[-1]
    np.testing.assert_allclose(1.0 / (np.diff(pos) * DT), f_mid, rtol=1e-2)


def test_a_steady_flow_has_no_cycles():
    pos, _ = boundaries(np.full(4000, 250.0) + 1e-6 * np.sin(np.arange(4000)))
    assert pos.size == 0


def _integrate(values_fn, q, t, settling=None):
    """Cycle integrals of ``values_fn(t)`` with boundaries from the flow ``q``; with a
    ``settling``, updated at each closed cycle, stopping once its window is complete."""
    det = CycleDetector(DT)
    ci = CycleIntegrals(t[0], values_fn(t[0]), q[0], DT)
    det.push(q[0])
    for i in range(1, t.size):
        pos = det.push(q[i])
        closed = ci.add(t[i], values_fn(t[i]), q[i], None if pos is None else pos - (i - 1))
        if settling is not None and closed is not None:
            settling.update(ci.cycles)
            if settling.complete(ci.cycles):
                break
    return ci


def test_whole_period_average_of_a_sinusoid_is_exact():
    """Boundaries from a flow of period 1/f0 (not a whole number of samples); the
    average of a sinusoid of that period (and of its mean offset) over the detected
    whole cycles is its mean to 1e-4 of its amplitude (the window of the latter half
    misses by up to ~1e-2)."""
    f0 = 156.0
    t = np.arange(8192) * DT
    q = 100.0 + 50.0 * np.sin(2 * np.pi * f0 * t)

    def values(tt):
        return np.array([3.0 + np.sin(2 * np.pi * f0 * tt + 0.7), np.cos(2 * np.pi * f0 * tt) ** 2])

    ci = _integrate(values, q, t)
    assert len(ci.cycles) > 20
    for n in (1, 5, 20):
        mean, rms_dq, t0, t1 = cycle_average(ci.cycles[2 : 2 + n])
        np.testing.assert_allclose(mean, [3.0, 0.5], atol=1e-4)
        assert (t1 - t0) * f0 == pytest.approx(n, rel=1e-4)
        # RMS of dQ/dt of a sinusoid: amplitude * 2 pi f0 / sqrt(2)
        assert rms_dq == pytest.approx(50.0 * 2 * np.pi * f0 / np.sqrt(2), rel=1e-3)
    half = np.mean(3.0 + np.sin(2 * np.pi * f0 * t[t.size // 2 :] + 0.7))
    assert abs(half - 3.0) > 1e-4  # the latter half is not whole periods


def test_settling_waits_for_the_cycles_to_agree():
    """A pulse train whose amplitude grows to a limit (time constant 30 ms): settled only
    once consecutive cycles change by less than the tolerance; the averaged window then
    starts at the first cycle of the agreeing pairs."""
    f0, tau = 156.0, 0.03
    t = np.arange(8192) * DT
    amp = 1.0 - np.exp(-t / tau)
    q = 20.0 + 300.0 * amp * glottal_like(t, f0) / 320.0

    def values(tt):
        return np.array([1.0 - np.exp(-tt / tau), 2.0])

    st = Settling(tol=1e-3, pairs=2, n_periods=10, fields=(slice(0, 1),), q_index=-1)
    ci = _integrate(values, q, t, st)
    assert st.start is not None and st.complete(ci.cycles)
    assert max(st.changes[-2:]) <= 1e-3 < max(st.changes[:-2])
    window = st.window(ci.cycles)
    assert len(window) == 10
    # the transient has decayed to ~1e-3 per cycle there: exp(-t/tau) / (tau f0) < 1e-3
    assert np.exp(-window[0].t0 / tau) / (tau * f0) < 1.5e-3


def test_voice_rule_waits_for_the_transient_of_the_flow():
    """The growing pulse train of the repeat test, by the voice rule: not settled while
    the means of mean flow and RMS dQ/dt over the last two blocks of 4 cycles differ by
    more than the tolerance; the window then starts at the first of those 8 cycles and
    takes ``n_periods`` cycles, where the flow's amplitude changes by less than the
    tolerance over 4 cycles."""
    f0, tau, tol = 156.0, 0.03, 1e-3
    t = np.arange(8192) * DT
    amp = 1.0 - np.exp(-t / tau)
    q = 20.0 + 300.0 * amp * glottal_like(t, f0) / 320.0

    def values(tt):
        return np.array([1.0 - np.exp(-tt / tau), 2.0])

    st = VoiceSettling(tol, 12, (slice(0, 1),), -1)
    ci = _integrate(values, q, t, st)
    assert st.complete(ci.cycles) and len(st.window(ci.cycles)) == 12 == st.length
    assert st.changes[-1] <= tol < max(st.changes[:-1])
    assert st.start == len(ci.cycles) - 12  # the run stops with its window
    settled_at = st.window(ci.cycles)[VOICE_BLOCK * 2 - 1].t1
    # the flow's amplitude over 4 cycles changes by exp(-t/tau) (1 - exp(-4/(f0 tau))) there
    assert np.exp(-settled_at / tau) * (1 - np.exp(-4 / (f0 * tau))) < 1.5 * tol


def test_voice_rule_leaves_a_ringing_field_to_the_average_and_reports_its_noise():
    """A periodic flow and a two-cell field whose small cell (1e-4 of the volume) rings
    in a 3-cycle pattern (+-50%): settled on the flow at once (its first 8 cycles). The
    window's halves agree exactly when each holds whole patterns (12 cycles), not with
    10; by volume the ringing weighs 1e-4 of its plain L2 weight (and the norm is the
    big cell's, 1, instead of sqrt(1 + 1))."""
    f0 = 156.0
    t = np.arange(8192) * DT
    q = 100.0 + 50.0 * np.sin(2 * np.pi * f0 * t)
    pattern = np.array([1.0, 1.5, 0.5])

    def values(tt):
        return np.array([1.0, pattern[int(np.floor(tt * f0 + 0.25)) % 3], 0.0])

    changes = {}
    for n, w in ((12, None), (10, None), (10, np.array([1.0, 1e-4]))):
        st = VoiceSettling(1e-3, n, (slice(0, 2),), -1, weights=w)
        ci = _integrate(values, q, t, st)
        assert st.complete(ci.cycles) and st.start == 0 and len(ci.cycles) == n
        changes[n, w is None] = st.halves_change(ci.cycles)
    assert changes[12, True] < 5e-3 < changes[10, True]  # the trapezoid costs the jumps O(dt f0)
    assert changes[10, False] == pytest.approx(changes[10, True] * 1e-2 * np.sqrt(2), rel=0.05)


def test_a_motion_that_repeats_every_third_cycle_is_averaged_over_whole_repeats():
    """Flow periodic every cycle, a field that alternates in a 3-cycle pattern: settled
    with repeat 3 (consecutive cycles differ by 50%), averaged over a multiple of 3
    cycles (12 >= 10), whose mean is the pattern's mean."""
    f0 = 156.0
    t = np.arange(8192) * DT
    q = 100.0 + 50.0 * np.sin(2 * np.pi * f0 * t)
    pattern = np.array([1.0, 2.0, 3.0])

    def values(tt):
        return np.array([pattern[int(np.floor(tt * f0 + 0.25)) % 3], 0.0])

    st = Settling(tol=1e-2, pairs=2, n_periods=10, fields=(slice(0, 1),), q_index=-1)
    ci = _integrate(values, q, t, st)
    assert st.repeat == 3 and st.length == 12
    mean, *_ = cycle_average(st.window(ci.cycles))
    assert mean[0] == pytest.approx(2.0, abs=5e-3)  # the pattern's jumps cost the trapezoid O(dt f0)
