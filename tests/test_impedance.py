"""Impedance layer: the exact discretisation against the closed form of the paper's eq. 14."""
import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.linalg import expm

from controller.cascade import CascadeConfigurationError, Impedance, impedance_transition
from models.params import load_robot

PERIOD_S = 0.002
STIFFNESS = 500.0
MASS = 2.0
# damping ratios 2 (over), 0.3 (under) and exactly critical
DAMPINGS = {"over": 2.0 * 2.0 * np.sqrt(STIFFNESS * MASS),
            "under": 0.3 * 2.0 * np.sqrt(STIFFNESS * MASS),
            "critical": 2.0 * np.sqrt(STIFFNESS * MASS)}


def unit_step_response(mass, damping, stiffness, t):
    """Eq. 14: y = w/K + c1 exp(l1 t) + c2 exp(l2 t) from rest, for w = 1 (complex roots
    for under-damping; the repeated-root form at critical damping)."""
    t = np.asarray(t, dtype=float)
    discriminant = damping ** 2 - 4.0 * stiffness * mass
    if abs(discriminant) < 1e-9 * damping ** 2:
        omega = np.sqrt(stiffness / mass)
        return (1.0 - (1.0 + omega * t) * np.exp(-omega * t)) / stiffness
    delta = np.sqrt(complex(discriminant))
    l1, l2 = (-damping + delta) / (2 * mass), (-damping - delta) / (2 * mass)
    # y(0) = 0, y'(0) = 0: c1 + c2 = -1/K, l1 c1 + l2 c2 = 0
    c1 = -l2 / (stiffness * (l2 - l1))
    c2 = l1 / (stiffness * (l2 - l1))
    return np.real(1.0 / stiffness + c1 * np.exp(l1 * t) + c2 * np.exp(l2 * t))


def simulate(impedance, wrenches):
    return np.array([impedance.step(w)[0] for w in wrenches])


def axis_impedance(damping, mass=MASS, stiffness=STIFFNESS):
    return Impedance([mass] * 6, [damping] * 6, [stiffness] * 6, PERIOD_S)


@pytest.mark.parametrize("case", DAMPINGS)
def test_transition_matches_matrix_exponential(case):
    damping = DAMPINGS[case]
    system = np.array([[0.0, 1.0], [-STIFFNESS / MASS, -damping / MASS]])
    augmented = np.zeros((3, 3))
    augmented[:2, :2] = system
    augmented[1, 2] = 1.0 / MASS
    exact = expm(augmented * PERIOD_S)
    phi, gamma = impedance_transition(MASS, damping, STIFFNESS, PERIOD_S)
    assert_allclose(phi, exact[:2, :2], rtol=0, atol=1e-13)
    assert_allclose(gamma, exact[:2, 2], rtol=0, atol=1e-15)


def test_transition_is_continuous_through_critical_damping():
    critical = DAMPINGS["critical"]
    at, _ = impedance_transition(MASS, critical, STIFFNESS, 0.5)
    for relative in (1e-9, 1e-6, 1e-3):
        above, _ = impedance_transition(MASS, critical * (1 + relative), STIFFNESS, 0.5)
        below, _ = impedance_transition(MASS, critical * (1 - relative), STIFFNESS, 0.5)
        assert_allclose(above, at, atol=5 * relative)
        assert_allclose(below, at, atol=5 * relative)


@pytest.mark.parametrize("case", DAMPINGS)
def test_step_response_equals_closed_form(case):
    damping = DAMPINGS[case]
    wrench = np.array([3.0, -2.0, 1.0, 0.5, -0.25, 0.1])
    n = 1000
    deviations = simulate(axis_impedance(damping), [wrench] * n)
    t = PERIOD_S * np.arange(1, n + 1)
    expected = np.outer(unit_step_response(MASS, damping, STIFFNESS, t), wrench)
    assert_allclose(deviations, expected, rtol=0, atol=1e-9 * np.abs(wrench).max() / STIFFNESS)


@pytest.mark.parametrize("case", DAMPINGS)
def test_ramp_response_equals_closed_form_of_held_samples(case):
    # The wrench w_k = r k h is held over each period (ZOH); the exact response to that
    # staircase is the superposition of eq. 14 step responses at each increment.
    damping = DAMPINGS[case]
    rate_N_per_s = 50.0
    n = 400
    samples = rate_N_per_s * PERIOD_S * np.arange(n)
    deviations = simulate(axis_impedance(damping), [[w] * 6 for w in samples])[:, 0]
    increments = np.diff(samples, prepend=0.0)
    t_end = PERIOD_S * np.arange(1, n + 1)
    expected = np.array([
        sum(increments[k] * unit_step_response(MASS, damping, STIFFNESS, t_end[j] - PERIOD_S * k)
            for k in range(j + 1))
        for j in range(n)])
    assert_allclose(deviations, expected, rtol=0, atol=1e-9 * samples.max() / STIFFNESS)


def test_steady_state_is_inverse_stiffness_times_wrench():
    robot = load_robot()
    mass, damping, stiffness = (robot.array(f"controller.impedance.{key}")
                                for key in ("mass", "damping", "stiffness"))
    impedance = Impedance(mass, damping, stiffness, robot["bus.control_period_s"])
    wrench = np.array([4.0, -3.0, 2.0, 0.1, -0.05, 0.02])
    deviations = simulate(impedance, [wrench] * 5000)
    assert_allclose(deviations[-1], wrench / stiffness, rtol=1e-9)


def test_defaults_are_critically_damped_or_better():
    robot = load_robot()
    mass, damping, stiffness = (robot.array(f"controller.impedance.{key}")
                                for key in ("mass", "damping", "stiffness"))
    # robot.toml writes D = 2 sqrt(K M) to four significant digits
    assert np.all(damping / (2.0 * np.sqrt(stiffness * mass)) >= 1.0 - 5e-4)


def test_larger_mass_moves_slower():
    wrench = [5.0] * 6
    damping = DAMPINGS["critical"]
    light = simulate(axis_impedance(damping, mass=MASS), [wrench] * 500)[:, 0]
    heavy = simulate(axis_impedance(damping, mass=4 * MASS), [wrench] * 500)[:, 0]
    half = 0.5 * 5.0 / STIFFNESS
    assert np.argmax(heavy > half) > np.argmax(light > half)
    assert np.all(heavy[:25] < light[:25])


def test_larger_stiffness_deflects_less():
    wrench = [5.0] * 6
    soft = simulate(axis_impedance(DAMPINGS["critical"]), [wrench] * 2000)[:, 0]
    stiff = simulate(axis_impedance(DAMPINGS["critical"], stiffness=4 * STIFFNESS),
                     [wrench] * 2000)[:, 0]
    assert stiff.max() < soft.max()
    assert stiff[-1] < soft[-1]


@pytest.mark.parametrize("mass, damping, stiffness, named", [
    (-1.0, 10.0, 100.0, "mass"), (1.0, -0.1, 100.0, "damping"),
    (1.0, 10.0, 0.0, "stiffness"), (np.nan, 10.0, 100.0, "mass")])
def test_bad_parameters_are_named(mass, damping, stiffness, named):
    masses, dampings, stiffnesses = [1.0] * 6, [10.0] * 6, [100.0] * 6
    masses[3], dampings[3], stiffnesses[3] = mass, damping, stiffness
    with pytest.raises(CascadeConfigurationError, match=rf"controller.impedance.{named}\[4\]"):
        Impedance(masses, dampings, stiffnesses, PERIOD_S)
