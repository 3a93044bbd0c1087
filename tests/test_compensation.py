"""The pieces of the compensation search (tissue/compensation.py), each on its own
contract; tests/test_tissue.py runs the whole search on synthetic SPL curves."""

import math

import pytest

from vfedema.tissue import compensation as c
from vfedema.tissue.compensation import CompensationError, CompensationOptions


def test_first_round_spreads_the_guess_or_measures_a_slope():
    assert c._first_round(400.0, 6.0, None, 2, 10.0) == [400.0, 406.0]
    assert c._first_round(400.0, -6.0, 1e-4, 3, 10.0) == [400.0, 397.0, 394.0]
    assert c._first_round(400.0, 6.0, 1e-4, 1, 10.0) == [400.0]  # a slope is known
    assert c._first_round(400.0, 6.0, None, 1, 10.0) == [400.0, 410.0]  # finite difference


@pytest.mark.parametrize(
    "given, spread", [(None, 10.0), (math.nan, 10.0), (0.0, 10.0), (3.0, 3.0), (-1e-5, -1e-2), (2e-3, 1e-2)]
)
def test_spread_falls_back_to_the_fd_step_and_has_a_floor(given, spread):
    assert c._spread(given, 10.0) == spread


def test_usable_slope_is_finite_and_positive():
    assert c._usable_slope(2e-5) == 2e-5
    for bad in (None, math.nan, 0.0, -1.0, math.inf):
        assert c._usable_slope(bad) is None or bad == math.inf


def test_rising_bracket_is_the_tightest_with_the_lower_psub_below():
    below = [(400.0, 0.9), (410.0, 0.95), (430.0, 0.8)]
    above = [(420.0, 1.1), (450.0, 1.2), (405.0, 1.05)]
    assert c._rising_bracket(below, above) == ((400.0, 0.9), (405.0, 1.05))
    assert c._rising_bracket([(500.0, 0.9)], [(450.0, 1.1)]) is None  # falling only


def test_bracket_candidates_root_and_hedges_toward_the_wider_end():
    # a line through (400, 0) and (420, 2): the root of target 0.5 is 405, the wider end 420
    cands = c._bracket_candidates(((400.0, 0.0), (420.0, 2.0)), 0.5, 3)
    assert cands[0] == pytest.approx(405.0)
    assert cands[1:] == pytest.approx([405.0 + 15.0 / 6, 405.0 + 2 * 15.0 / 6])
    assert c._bracket_candidates(((400.0, 0.0), (420.0, 2.0)), 1.5, 1) == pytest.approx([415.0])


def test_parabola_vertex_of_three_runs():
    f = lambda p: 3.0 - 0.01 * (p - 505.0) ** 2  # noqa: E731
    xv, yv = c._parabola_vertex((490.0, f(490.0)), (500.0, f(500.0)), (520.0, f(520.0)))
    assert xv == pytest.approx(505.0) and yv == pytest.approx(3.0)
    assert c._parabola_vertex((1.0, 1.0), (2.0, 2.0), (3.0, 3.0))[0] == 2.0  # a line


def test_turns_at_needs_both_neighbours_on_the_best_runs_side():
    best = (500.0, 0.9)  # below the target 1.0
    assert c._turns_at(best, [(490.0, 0.8)], [(510.0, 0.85)], 1.0)
    assert not c._turns_at(best, [(490.0, 0.8)], [(510.0, 0.95)], 1.0)  # rises past it
    assert not c._turns_at(best, [], [(510.0, 0.85)], 1.0)


def test_turning_candidates_vertex_or_not_reachable():
    f = lambda p: 1.1 - 1e-4 * (p - 505.0) ** 2  # noqa: E731
    left, best, right = (490.0, f(490.0)), (500.0, f(500.0)), (520.0, f(520.0))
    cands = c._turning_candidates(best, left, right, 1.099, 1e-4, 2, lambda p: False, [])
    assert cands[0] == pytest.approx(505.0) and cands[1] == pytest.approx(505.0 + 15.0 / 4)
    with pytest.raises(CompensationError, match="local maximum of about 1.1 Pa near p_sub = 505 Pa"):
        c._turning_candidates(best, left, right, 1.2, 1e-4, 2, lambda p: False, [])
    with pytest.raises(CompensationError, match="not reachable"):  # the vertex ran already
        c._turning_candidates(best, left, right, 1.099, 1e-4, 2, lambda p: True, [])


def test_falling_candidates_step_down_by_the_span_searched():
    hist = [(500.0, 1.0), (530.0, 0.9)]
    assert c._falling_candidates(hist, 1.2, 50.0, 10.0, 2) == [470.0, 440.0]
    assert c._falling_candidates([(500.0, 1.0)], 1.2, 495.0, 10.0, 2) == [495.0, 495.0]
    with pytest.raises(CompensationError, match="down to the lower bound 50 Pa"):
        c._falling_candidates([(50.0, 1.0), (60.0, 0.9)], 1.2, 50.0, 10.0, 2)


def test_newton_candidates_secant_to_the_nearest_run():
    hist = [(400.0, 1.0), (410.0, 1.2), (300.0, 5.0)]
    cands, slope = c._newton_candidates((410.0, 1.2), hist, 1.5, None, 3)
    assert slope == pytest.approx(0.02) and cands == pytest.approx([425.0, 426.5, 428.0])
    cands, slope = c._newton_candidates((400.0, 1.0), [(400.0, 1.0)], 1.5, 0.05, 1)  # the given slope
    assert (cands, slope) == ([410.0], 0.05)
    with pytest.raises(CompensationError, match="SPL does not increase"):
        c._newton_candidates((410.0, 0.8), [(400.0, 1.0), (410.0, 0.8)], 1.5, 0.05, 2)


def test_final_slope_from_the_two_nearest_runs_if_rising():
    assert c._final_slope([(400.0, 1.0), (410.0, 1.2), (300.0, 0.0)], 410.0, None) == pytest.approx(0.02)
    assert c._final_slope([(400.0, 1.0), (410.0, 0.8)], 410.0, 0.03) == 0.03
    assert math.isnan(c._final_slope([(400.0, 1.0)], 400.0, None))


def test_runs_clamp_run_once_and_record_failures():
    calls = []

    def many(ps):
        calls.append(ps)
        return [(math.nan, "inverted") if p > 600 else (p / 1000, p) for p in ps]

    runs = c._Runs(many, 0.45, CompensationOptions(psub_min_pa=100.0, psub_max_pa=700.0))
    runs.run([50.0, 400.0, 400.0, 650.0])
    runs.run([100.0, 400.0, 650.0, 500.0])  # the tried ones are not run again
    assert calls == [[100.0, 400.0, 650.0], [500.0]]
    assert runs.hist == [(100.0, 0.1), (400.0, 0.4), (500.0, 0.5)] and runs.n() == 4
    assert runs.fails.runs == [(650.0, "inverted")]
    assert runs.best() in ((400.0, 0.4), (500.0, 0.5)) and runs.ran(20.0) and not runs.ran(450.0)
    assert not runs.converged()
    runs.opts = CompensationOptions(max_iter=4)
    with pytest.raises(CompensationError, match="not reachable within 4 voicing runs"):
        runs.check_budget()


@pytest.mark.parametrize(("first_slope", "runs"), [("proportional", 2), ("difference", 3)])
def test_first_slope_proportional_or_a_difference(first_slope, runs):
    """One run a round and no slope known: "proportional" runs the guess alone and takes
    p_rms / p_sub as the slope (on p_rms ~ p_sub^1.13, a miss of 2.5% is then within
    1e-4 Pa in one more run); "difference" runs the guess and the guess + 10 Pa first,
    which misses a root 7 Pa away and needs a third."""
    target = 0.025
    p_root = 407.0

    def prms(p):
        return target * (p / p_root) ** 1.13

    opts = CompensationOptions(first_slope=first_slope)
    out = c.compensate(lambda p: (prms(p), p), target, 400.0, opts)
    assert abs(out.p_rms_pa - target) <= opts.tol_pa
    assert out.runs == runs
    assert c.proportional_slope(400.0, prms(400.0)) == pytest.approx(prms(400.0) / 400.0)
    with pytest.raises(Exception, match="first_slope"):
        CompensationOptions(first_slope="secant")
