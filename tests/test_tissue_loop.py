"""The pieces of the tissue run (tissue/loop.py) on their own; tests/test_tissue.py
runs it whole (new, killed and resumed) with a synthetic evaluator."""

import numpy as np
import pytest

from vfedema.tissue.compensation import CompensationResult
from vfedema.tissue.evaluator import VoicingOutcome
from vfedema.tissue.loop import _extrapolate_psub, _Stand, _tissue_step
from vfedema.tissue.settings import TissueParameters


def test_extrapolate_psub_from_the_last_two_steps():
    assert _extrapolate_psub([(0.0, 400.0)], 0.5) == 400.0
    assert _extrapolate_psub([(0.0, 400.0), (1.0, 410.0)], 1.5) == 415.0
    assert _extrapolate_psub([(1.0, 400.0), (1.0, 410.0)], 1.5) == 410.0


def test_stand_finished_at_the_final_time_or_a_zero_step():
    s = _Stand(0.2, np.ones(3), np.zeros(3), 0.1, None, [(0.2, 400.0)], None)
    assert s.finished(0.2) and not s.finished(0.3)
    s.dt = 0.0
    assert s.finished(0.3)


def test_tissue_step_euler_then_compensation_at_the_new_swelling():
    tp = TissueParameters(K=1e-5, t_final_h=1.0)
    n = 4
    calls = []

    def compensator(mu, target, guess, slope, correction):
        calls.append((mu.copy(), target, guess, slope, correction))
        out = VoicingOutcome(guess + 2.0, target, np.full(n, 1e3), np.zeros(n), {"p_rms_pa": target}, *[None] * 3)
        return CompensationResult(guess + 2.0, out, target, 3e-5, 2, [(guess, 0.9 * target), (guess + 2.0, target)])

    s = _Stand(0.0, np.ones(n), np.full(n, 0.1), 0.05, 1e-5, [(0.0, 400.0)], None)
    new, rec = _tissue_step(s, compensator, 0.024, tp.K, tp)
    mu, target, guess, slope, correction = calls[0]
    np.testing.assert_allclose(mu, 1.005)
    assert (target, guess, slope, correction) == (0.024, 400.0, 1e-5, None)
    assert new.t == pytest.approx(0.05) and new.history == [(0.0, 400.0), (new.t, 402.0)]
    assert new.correction == 2.0 and new.slope == 3e-5
    assert rec.psub_pa == 402.0 and rec.runs == 2 and rec.dt_h == new.dt
    # the record's summary is the run's plus the compensation's history and first guess
    assert rec.summary == {
        "p_rms_pa": 0.024,
        "compensation_history_pa": [(400.0, 0.9 * 0.024), (402.0, 0.024)],
        "compensation_guess_pa": 400.0,
    }
