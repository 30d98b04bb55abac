"""Pure functions on python-control systems: poles, damping, margins, delay limit, bandwidth.

Every function takes LTI systems (continuous or discrete, SISO) and returns numbers; nothing
here knows about the robot. Frequencies are in rad/s, times in s, also for discrete systems
(python-control reports discrete frequencies in rad/s of the sample clock).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import control as ct
import numpy as np

from cosim.analysis import AnalysisError

# Discrete poles closer to the origin than this are pure sample delays (dead-beat): they have
# no finite continuous equivalent and are left out of damping figures.
DEADBEAT_POLE_RADIUS = 1e-9


@dataclass(frozen=True)
class PoleFigures:
    """Damping figures of a system's poles (continuous equivalents for discrete systems).

    Attributes
    ----------
    damping_ratio : float
        Smallest damping ratio over all poles: ``>= 1`` means critically damped or better.
    least_damped_natural_frequency_rad_s : float
        Natural frequency of that least damped pole.
    dominant_natural_frequency_rad_s, dominant_damping_ratio : float
        Natural frequency and damping ratio of the dominant (slowest decaying) pole.
    dominant_pole : complex
        That pole, in the system's own domain (s or z).
    stable : bool
        All poles in the open left half plane (continuous) or the open unit disc (discrete).
    """

    damping_ratio: float
    least_damped_natural_frequency_rad_s: float
    dominant_natural_frequency_rad_s: float
    dominant_damping_ratio: float
    dominant_pole: complex
    stable: bool


@dataclass(frozen=True)
class LoopMargins:
    """Stability margins of an open loop ``L`` closed by unit negative feedback.

    Attributes
    ----------
    gain_margin : float
        Factor by which the loop gain may grow (inf when the phase never crosses −180°).
    phase_margin_deg : float
        Phase margin at the gain crossover that sets the delay limit, degrees.
    gain_crossover_rad_s : float
        That gain crossover frequency (nan when ``|L|`` never crosses 1).
    delay_limit_s : float
        Smallest added pure delay that makes the closed loop marginally stable:
        the minimum over gain crossovers of phase margin / crossover frequency.
    """

    gain_margin: float
    phase_margin_deg: float
    gain_crossover_rad_s: float
    delay_limit_s: float


def _require_siso(sys: ct.LTI, what: str) -> None:
    if not isinstance(sys, ct.LTI):
        raise AnalysisError(f"{what}: expected a python-control LTI system, got {type(sys)!r}")
    if not sys.issiso():
        raise AnalysisError(f"{what}: expected a SISO system, got {sys.ninputs} inputs and "
                            f"{sys.noutputs} outputs")


def is_stable(sys: ct.LTI) -> bool:
    """True if every pole is strictly stable (Re s < 0, or |z| < 1 for discrete systems)."""
    poles = np.atleast_1d(sys.poles())
    if sys.isdtime(strict=True):
        return bool(np.all(np.abs(poles) < 1.0))
    return bool(np.all(poles.real < 0.0))


def pole_figures(sys: ct.LTI) -> PoleFigures:
    """Damping ratios and natural frequencies of a system's poles.

    Parameters
    ----------
    sys : LTI
        Continuous or discrete system (typically a closed loop).

    Returns
    -------
    PoleFigures

    Examples
    --------
    >>> figures = pole_figures(ct.tf([25.0], [1.0, 3.0, 25.0]))
    >>> round(figures.dominant_damping_ratio, 6), round(figures.dominant_natural_frequency_rad_s, 6)
    (0.3, 5.0)
    """
    _require_siso(sys, "pole_figures")
    poles = np.atleast_1d(sys.poles()).astype(complex)
    if sys.isdtime(strict=True):
        poles = poles[np.abs(poles) > DEADBEAT_POLE_RADIUS]
        s_poles = np.log(poles) / sys.dt
    else:
        s_poles = poles
    if s_poles.size == 0:
        raise AnalysisError("pole_figures: the system has no finite poles")
    natural_frequency = np.abs(s_poles)
    with np.errstate(invalid="ignore", divide="ignore"):
        damping = np.where(natural_frequency > 0.0, -s_poles.real / natural_frequency, -1.0)
    dominant = int(np.argmax(s_poles.real))
    least = int(np.argmin(damping))
    return PoleFigures(damping_ratio=float(damping[least]),
                       least_damped_natural_frequency_rad_s=float(natural_frequency[least]),
                       dominant_natural_frequency_rad_s=float(natural_frequency[dominant]),
                       dominant_damping_ratio=float(damping[dominant]),
                       dominant_pole=complex(poles[dominant]),
                       stable=is_stable(sys))


def pole_near(sys: ct.LTI, natural_frequency_rad_s: float) -> tuple[float, float]:
    """Damping ratio and natural frequency of the pole whose natural frequency is nearest.

    Finds a known mode (e.g. the designed impedance ``√(K/M)``) among a loop's poles.
    """
    _require_siso(sys, "pole_near")
    poles = np.atleast_1d(sys.poles()).astype(complex)
    if sys.isdtime(strict=True):
        poles = np.log(poles[np.abs(poles) > DEADBEAT_POLE_RADIUS]) / sys.dt
    magnitude = np.abs(poles)
    nearest = int(np.argmin(np.abs(np.log(magnitude / natural_frequency_rad_s))))
    return float(-poles[nearest].real / magnitude[nearest]), float(magnitude[nearest])


def loop_margins(open_loop: ct.LTI) -> LoopMargins:
    """Gain and phase margins and the delay limit of an open loop under unit negative feedback.

    The delay limit is the smallest pure delay that brings a closed-loop pole onto the
    stability boundary: at each gain crossover ``ω_c`` a delay ``τ`` lags the phase by
    ``ω_c τ``, so the loop loses stability at ``τ = PM / ω_c`` (PM in rad, taken in
    [0, 2π)), minimised over the crossovers.

    Parameters
    ----------
    open_loop : LTI
        SISO loop transfer function L (continuous or discrete) whose closed loop is stable.

    Returns
    -------
    LoopMargins

    Raises
    ------
    AnalysisError
        If ``open_loop`` is not SISO or its closed loop ``L / (1 + L)`` is unstable.

    Examples
    --------
    >>> margins = loop_margins(ct.tf([4.0], [1.0, 0.0]))
    >>> round(margins.phase_margin_deg, 6), round(margins.delay_limit_s, 6)
    (90.0, 0.392699)
    """
    _require_siso(open_loop, "loop_margins")
    if not is_stable(ct.feedback(open_loop, 1)):
        raise AnalysisError("loop_margins: the closed loop is unstable, margins are undefined")
    # Discrete loops: 'frd' (frequency response). The polynomial method loses all accuracy
    # on the high-order discrete loops of this package (a 23-state impedance loop: GM 1.54
    # instead of the 1.77 that bisection on the gain confirms).
    method = "frd" if open_loop.isdtime(strict=True) else "best"
    gain_margins, phase_margins_deg, _, _, crossovers_rad_s, _ = ct.stability_margins(
        open_loop, returnall=True, method=method)
    gain_margins = np.atleast_1d(gain_margins)
    # The gain margin that matters is the smallest factor above 1 (gain increase).
    rising = gain_margins[gain_margins > 1.0]
    gain_margin = float(np.min(rising)) if rising.size else math.inf
    crossovers_rad_s = np.atleast_1d(crossovers_rad_s)
    keep = crossovers_rad_s > 0.0
    crossovers_rad_s = crossovers_rad_s[keep]
    phase_margins_deg = np.atleast_1d(phase_margins_deg)[keep]
    if crossovers_rad_s.size == 0:
        return LoopMargins(gain_margin=gain_margin, phase_margin_deg=math.inf,
                           gain_crossover_rad_s=math.nan, delay_limit_s=math.inf)
    delays_s = np.radians(np.mod(phase_margins_deg, 360.0)) / crossovers_rad_s
    worst = int(np.argmin(delays_s))
    return LoopMargins(gain_margin=gain_margin, phase_margin_deg=float(phase_margins_deg[worst]),
                       gain_crossover_rad_s=float(crossovers_rad_s[worst]),
                       delay_limit_s=float(delays_s[worst]))


def bandwidth_rad_s(closed_loop: ct.LTI, drop_dB: float = -3.0) -> float:
    """First frequency where a closed loop's gain falls ``drop_dB`` below its DC gain.

    Works for continuous and discrete systems (``ct.bandwidth`` 0.10.2 evaluates discrete
    systems at ``z = jω`` and fails). Searches up to the Nyquist frequency for discrete
    systems; returns inf if the gain never drops that far.

    Parameters
    ----------
    closed_loop : LTI
        SISO system with finite, non-zero DC gain.
    drop_dB : float
        Negative drop in dB.

    Returns
    -------
    float
        Bandwidth in rad/s.
    """
    _require_siso(closed_loop, "bandwidth_rad_s")
    if not drop_dB < 0.0:
        raise AnalysisError(f"bandwidth_rad_s: drop_dB must be negative, got {drop_dB}")
    dc_gain = abs(complex(closed_loop.dcgain()))
    if not math.isfinite(dc_gain) or dc_gain == 0.0:
        raise AnalysisError(f"bandwidth_rad_s: DC gain must be finite and non-zero, got {dc_gain}")
    threshold = dc_gain * 10.0 ** (drop_dB / 20.0)
    if closed_loop.isdtime(strict=True):
        top_rad_s = math.pi / closed_loop.dt
    else:
        poles_zeros = np.abs(np.concatenate([closed_loop.poles(), closed_loop.zeros()]))
        top_rad_s = 1e3 * max(float(np.max(poles_zeros, initial=1.0)), 1.0)
    omega = np.geomspace(top_rad_s * 1e-7, top_rad_s, 4000)
    below = np.nonzero(_gain(closed_loop, omega) < threshold)[0]
    if below.size == 0:
        return math.inf
    low, high = omega[max(below[0] - 1, 0)], omega[below[0]]
    for _ in range(60):
        middle = math.sqrt(low * high)
        if _gain(closed_loop, np.array([middle]))[0] < threshold:
            high = middle
        else:
            low = middle
    return math.sqrt(low * high)


def _gain(sys: ct.LTI, omega_rad_s: np.ndarray) -> np.ndarray:
    return np.abs(sys.frequency_response(omega_rad_s).complex).ravel()


def with_delay(sys: ct.LTI, delay_s: float, pade_order: int = 6) -> ct.LTI:
    """The system followed by a pure delay.

    Discrete systems get the delay as whole samples (rounded up: a delay that is not a
    multiple of the period reaches the next sample); continuous systems as a Padé
    approximant of ``pade_order``.
    """
    if delay_s < 0.0:
        raise AnalysisError(f"with_delay: delay_s must be non-negative, got {delay_s}")
    if sys.isdtime(strict=True):
        samples = int(math.ceil(delay_s / sys.dt - 1e-9))
        return sys * ct.tf([1.0], [1.0] + [0.0] * samples, sys.dt) if samples else sys
    if delay_s == 0.0:
        return sys
    numerator, denominator = ct.pade(delay_s, pade_order)
    return sys * ct.tf(numerator, denominator)
