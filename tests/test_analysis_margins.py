"""Closed forms for the analysis' pure functions on python-control systems."""
import math

import control as ct
import numpy as np
import pytest
from numpy.testing import assert_allclose

from cosim.analysis import AnalysisError
from cosim.analysis.margins import (bandwidth_rad_s, is_stable, loop_margins, pole_figures,
                                    with_delay)


@pytest.mark.parametrize("natural_frequency_rad_s, damping_ratio",
                         [(5.0, 0.3), (40.0, 0.707), (120.0, 0.05)])
def test_second_order_damping_and_frequency_are_analytic(natural_frequency_rad_s,
                                                         damping_ratio):
    wn, zeta = natural_frequency_rad_s, damping_ratio
    system = ct.tf([wn ** 2], [1.0, 2.0 * zeta * wn, wn ** 2])
    figures = pole_figures(system)
    assert_allclose(figures.dominant_natural_frequency_rad_s, wn, rtol=1e-12)
    assert_allclose(figures.dominant_damping_ratio, zeta, rtol=1e-12)
    assert_allclose(figures.damping_ratio, zeta, rtol=1e-12)
    assert_allclose(figures.dominant_pole.real, -zeta * wn, rtol=1e-12)
    # A zero-order hold maps s to z = exp(s T): the continuous equivalents are exact.
    discrete = pole_figures(ct.c2d(system, 1e-3))
    assert_allclose(discrete.dominant_natural_frequency_rad_s, wn, rtol=1e-9)
    assert_allclose(discrete.dominant_damping_ratio, zeta, rtol=1e-9)
    assert discrete.stable


def test_overdamped_system_reports_its_slow_pole_as_dominant():
    system = ct.tf([6.0], [1.0, 5.0, 6.0])       # poles -2 and -3
    figures = pole_figures(system)
    assert_allclose(figures.dominant_pole, -2.0, rtol=1e-12)
    assert_allclose(figures.damping_ratio, 1.0, rtol=1e-12)


def test_delay_limit_of_an_integrator_is_quarter_period_over_gain():
    gain = 4.0
    margins = loop_margins(ct.tf([gain], [1.0, 0.0]))
    assert_allclose(margins.phase_margin_deg, 90.0, rtol=1e-9)
    assert_allclose(margins.gain_crossover_rad_s, gain, rtol=1e-9)
    assert_allclose(margins.delay_limit_s, math.pi / 2.0 / gain, rtol=1e-9)
    assert margins.gain_margin == math.inf


def test_delay_limit_is_phase_margin_over_crossover_and_where_stability_is_lost():
    gain, pole_rad_s = 50.0, 5.0
    loop = ct.tf([gain], [1.0, pole_rad_s, 0.0])
    # |L(jw)| = 1: w^4 + a^2 w^2 - k^2 = 0.
    crossover = math.sqrt((-pole_rad_s ** 2 + math.sqrt(pole_rad_s ** 4 + 4 * gain ** 2)) / 2)
    phase_margin_rad = math.pi / 2 - math.atan(crossover / pole_rad_s)
    margins = loop_margins(loop)
    assert_allclose(margins.gain_crossover_rad_s, crossover, rtol=1e-6)
    assert_allclose(math.radians(margins.phase_margin_deg), phase_margin_rad, rtol=1e-6)
    assert_allclose(margins.delay_limit_s, phase_margin_rad / crossover, rtol=1e-6)
    # The closed loop with a (high-order Padé) delay is stable just below, unstable above.
    below = with_delay(loop, 0.98 * margins.delay_limit_s, pade_order=10)
    above = with_delay(loop, 1.02 * margins.delay_limit_s, pade_order=10)
    assert is_stable(ct.feedback(below, 1))
    assert not is_stable(ct.feedback(above, 1))


def test_discrete_delay_limit_matches_whole_sample_delays():
    period_s = 1e-3
    loop = ct.c2d(ct.tf([30.0], [0.02, 1.0, 0.0]), period_s)
    limit_s = loop_margins(loop).delay_limit_s
    samples = int(math.floor(limit_s / period_s))
    assert samples >= 2
    assert is_stable(ct.feedback(with_delay(loop, samples * period_s), 1))
    assert not is_stable(ct.feedback(with_delay(loop, (samples + 1) * period_s), 1))


def test_bandwidth_of_first_order_lag_is_analytic_continuous_and_discrete():
    corner_rad_s = 30.0
    lag = ct.tf([1.0], [1.0 / corner_rad_s, 1.0])
    expected = corner_rad_s * math.sqrt(10 ** 0.3 - 1.0)
    assert_allclose(bandwidth_rad_s(lag), expected, rtol=1e-6)
    assert_allclose(bandwidth_rad_s(lag), ct.bandwidth(lag), rtol=1e-4)
    # Sampled 100 times faster than the corner, the discrete lag is within 1 %.
    assert_allclose(bandwidth_rad_s(ct.c2d(lag, 2 * math.pi / corner_rad_s / 100)), expected,
                    rtol=1e-2)


def test_bad_inputs_raise_named_errors():
    with pytest.raises(AnalysisError, match="unstable"):
        loop_margins(ct.tf([1.0], [1.0, -1.0, 0.0]))
    with pytest.raises(AnalysisError, match="SISO"):
        pole_figures(ct.rss(2, 2, 2))
    with pytest.raises(AnalysisError, match="drop_dB"):
        bandwidth_rad_s(ct.tf([1.0], [1.0, 1.0]), drop_dB=3.0)
    with pytest.raises(AnalysisError, match="delay_s"):
        with_delay(ct.tf([1.0], [1.0, 1.0]), -1.0)


def test_discrete_gain_margin_is_the_gain_where_stability_is_lost():
    loop = ct.c2d(ct.tf([30.0], [0.02, 1.0, 0.0]), 1e-3) * ct.tf([1.0], [1.0, 0.0, 0.0], 1e-3)
    margin = loop_margins(loop).gain_margin
    assert 1.0 < margin < math.inf
    assert is_stable(ct.feedback(0.99 * margin * loop, 1))
    assert not is_stable(ct.feedback(1.01 * margin * loop, 1))
