"""Pass figures of the scenarios (docs/scenarios.md), computed from a run's results.

A scenario's ``[figures]`` table names the ``kind`` and its options; `compute_figures`
returns the figures and ``passed``. Every kind is a pure function of the results array.
Signals are read by their system names (``plant.pose[1]``, ``controller.pose_cmd[1]``, ...),
so the scenario must record them.
"""
from __future__ import annotations

import inspect
from typing import Callable, Mapping

import numpy as np

# the scenarios' goals (docs/scenarios.md)
TRACKING_RMS_PCT_MAX = 0.5
ID_RMS_DIFF_PCT_MAX = 2.0
WRENCH_MAX_ERROR_PCT_MAX = 1.0          # no noise; 5 % with quantisation and friction
DETECT_MS_MAX = 20.0
STOP_MS_MAX = 100.0
DIRECTION_ERROR_DEG_MAX = 10.0
RETURN_ERROR_MM_MAX = 1.0
COMPLIANT_FORCE_ERROR_PCT_MAX = 5.0     # issue 16: the estimate while complying
RELEASE_RESIDUAL_N_MAX = 0.3            # and what is left of it after the release
WRENCH_BODIES_ERROR_PCT_MAX = 5.0       # issue 16: every load on the platform, a crank, a rod
COMPLIANT_SETTLE_S = 0.1                # from this long after entering COMPLIANT
RELEASE_SETTLE_S = 0.3                  # from this long after the load is gone
MODE_COMPLIANT = 2                      # controller.mode (docs/controller.md)

LEGS = range(1, 7)

# the unit of each pass figure, by its name's suffix (names carry their unit)
_UNITS = {"_pct": "%", "_ms": "ms", "_deg": "deg", "_mm": "mm", "_N": "N"}


def judged(figures: dict, limits: Mapping[str, float]) -> dict:
    """`figures` with ``limits`` (pass figure -> its largest passing value) and ``passed``
    (every pass figure within its limit; NaN fails)."""
    return {**figures, "limits": dict(limits),
            "passed": all(bool(figures[name] <= limit) for name, limit in limits.items())}


def figure_checks(figures: Mapping[str, object]) -> list[dict]:
    """One check per pass figure of `figures` (as `judged` returns them), or one failed
    ``figures`` check naming why they could not be computed (``figures_error``)."""
    if "figures_error" in figures:
        return [check("figures", figures["figures_error"], "computable", None, False)]
    return [check(name, float(figures[name]), float(limit),
                  next((u for suffix, u in _UNITS.items() if name.endswith(suffix)), None),
                  bool(figures[name] <= limit))
            for name, limit in figures.get("limits", {}).items()]


def check(name: str, value, limit, unit: str | None, passed: bool, detail: str | None = None,
          kind: str = "figure") -> dict:
    """One entry of a summary's ``checks`` (the schema is in docs/scenarios.md)."""
    entry = {"name": name, "kind": kind, "value": value, "limit": limit, "unit": unit,
             "passed": bool(passed)}
    if detail:
        entry["detail"] = detail
    return entry


def _columns(results: np.ndarray, base: str, indices) -> np.ndarray:
    """Columns ``base[i]`` for i in `indices`, stacked as (n_rows, len(indices))."""
    missing = [f"{base}[{i}]" for i in indices if f"{base}[{i}]" not in results.dtype.names]
    if missing:
        raise KeyError(f"figures need the recorded signal(s) {', '.join(missing)}")
    return np.column_stack([results[f"{base}[{i}]"].astype(float) for i in indices])


def _after(results: np.ndarray, t_s: float) -> np.ndarray:
    keep = results["time"] >= t_s - 1e-12
    if not keep.any():
        raise ValueError(f"no recorded samples after t = {t_s} s (run ends at "
                         f"{results['time'][-1]} s)")
    return keep


def tracking(results: np.ndarray, amplitude_m: float, settle_s: float = 0.0,
             lead_s: float = 0.0) -> dict:
    """RMS distance between the plant's platform position and the user path after
    `settle_s`, in % of `amplitude_m` (goal of track_*).

    The user path is the controller's ``pose_cmd`` taken `lead_s` earlier (the controller
    commands the path ``controller.trajectory.lead_time`` ahead to compensate lag).
    """
    keep = _after(results, settle_s)
    t = results["time"]
    commanded = _columns(results, "controller.pose_cmd", (1, 2, 3))
    wanted = np.column_stack([np.interp(t[keep] - lead_s, t, commanded[:, j])
                              for j in range(3)])
    actual = _columns(results, "plant.pose", (1, 2, 3))[keep]
    error_m = np.linalg.norm(actual - wanted, axis=1)
    rms_pct = 100.0 * float(np.sqrt(np.mean(error_m**2))) / amplitude_m
    return judged({"rms_error_pct": rms_pct, "max_error_mm": 1e3 * float(np.max(error_m))},
                  {"rms_error_pct": TRACKING_RMS_PCT_MAX})


def _band_limited(values: np.ndarray, time_s: np.ndarray, band_s: float
                  ) -> tuple[slice, np.ndarray]:
    """Centred moving average of `values` (rows at `time_s`) over `band_s`: (the rows whose
    whole window lies inside the record, their averages).

    Raises
    ------
    ValueError
        The record is too coarse for the window (fewer than 11 samples per window).
    """
    interval_s = float(np.median(np.diff(time_s)))
    half = int(round(0.5 * band_s / interval_s))
    if half < 5:
        raise ValueError(f"id_check: band_s = {band_s} s needs records at most "
                         f"{band_s / 10} s apart, they are {interval_s} s apart")
    kernel = np.full(2 * half + 1, 1.0 / (2 * half + 1))
    averaged = np.column_stack([np.convolve(values[:, j], kernel, "valid")
                                for j in range(values.shape[1])])
    return slice(half, len(time_s) - half), averaged


def id_check(results: np.ndarray, settle_s: float = 0.0, band_s: float = 0.0) -> dict:
    """RMS of the controller's expected minus the plant's true joint torques after
    `settle_s`, in % of the true torques' peak (goal of id_check).

    With `band_s` > 0 both torques are first averaged over a centred window of `band_s`
    (zero phase, the same on both), so the figure compares the model with the truth in the
    trajectory's band: the servos' own limit cycle (the position PID hunting by a tick, a
    tick is about a third of the peak torque here) puts 10-500 Hz dither on the true shaft
    torque that no rigid-body model predicts. That dither is reported apart
    (``servo_dither_rms_Nm``), and ``rms_diff_raw_pct`` is the figure on the raw samples.
    """
    keep = _after(results, settle_s)
    time_s = results["time"]
    expected = _columns(results, "controller.tau_expected", LEGS)
    true = _columns(results, "plant.joint_torque", LEGS)
    peak = float(np.max(np.abs(true[keep])))
    raw_pct = 100.0 * float(np.sqrt(np.mean((expected[keep] - true[keep]) ** 2))) / peak
    figures = {"rms_diff_raw_pct": raw_pct, "true_torque_peak_Nm": peak}
    rms_pct = raw_pct
    if band_s > 0.0:
        centre, averaged = _band_limited(np.hstack([expected, true]), time_s, band_s)
        expected_band, true_band = averaged[:, :len(LEGS)], averaged[:, len(LEGS):]
        settled = keep[centre]
        if not settled.any():
            raise ValueError(f"id_check: no {band_s} s window ends after t = {settle_s} s")
        rms_pct = 100.0 * float(np.sqrt(np.mean(
            (expected_band[settled] - true_band[settled]) ** 2))) / peak
        dither_Nm = true[centre][settled] - true_band[settled]
        figures["servo_dither_rms_Nm"] = float(np.sqrt(np.mean(dither_Nm ** 2)))
    return judged({"rms_diff_pct": rms_pct, **figures}, {"rms_diff_pct": ID_RMS_DIFF_PCT_MAX})


def wrench_static(results: np.ndarray, settle_s: float = 0.0,
                  max_error_pct_allowed: float = WRENCH_MAX_ERROR_PCT_MAX) -> dict:
    """Largest |wrench_est - true_wrench| (force part) after `settle_s`, in % of the largest
    true force (goal of wrench_static); also the error of the time-averaged estimate."""
    keep = _after(results, settle_s)
    estimate = _columns(results, "controller.wrench_est", (1, 2, 3))[keep]
    true = _columns(results, "plant.true_wrench", (1, 2, 3))[keep]
    scale = float(np.max(np.linalg.norm(true, axis=1)))
    error_pct = 100.0 * float(np.max(np.linalg.norm(estimate - true, axis=1))) / scale
    mean_pct = 100.0 * float(np.linalg.norm(np.mean(estimate - true, axis=0))) / scale
    return judged({"max_error_pct": error_pct, "mean_error_pct": mean_pct,
                   "true_force_peak_N": scale}, {"max_error_pct": max_error_pct_allowed})


def collision(results: np.ndarray, onset_s: float | None = None,
              onset_signal: str | None = None, tracking_mode: int = 0,
              rest_speed_m_s: float = 2e-3, rest_window_s: float = 0.02) -> dict:
    """Detection delay (mode leaves `tracking_mode`) and time to rest (platform speed below
    `rest_speed_m_s` for `rest_window_s`, first reached after the detection) after the force
    onset, ms (goal of collision). The onset is `onset_s` (a scripted push), or the first
    recorded time the 3-vector `onset_signal` is nonzero (an obstacle's contact force,
    ``"plant.contact_force"``)."""
    t = results["time"]
    if (onset_s is None) == (onset_signal is None):
        raise ValueError("collision figures need onset_s or onset_signal, not both")
    if onset_signal is not None:
        touching = np.flatnonzero(np.any(_columns(results, onset_signal, (1, 2, 3)) != 0.0,
                                         axis=1))
        if not touching.size:
            raise ValueError(f"collision figures: {onset_signal} is zero all run (no contact)")
        onset_s = float(t[touching[0]])
    mode = results["controller.mode"].astype(int)
    after = t >= onset_s - 1e-12
    detected = np.flatnonzero(after & (mode != tracking_mode))
    # times are whole ticks: round off the float noise of t - onset (20.000000000000018 ms
    # is 20 ms, and must pass a 20 ms goal)
    detect_ms = round(1e3 * (t[detected[0]] - onset_s), 9) if detected.size else float("inf")
    stop_ms = float("inf")
    if detected.size:
        position = _columns(results, "plant.pose", (1, 2, 3))
        speed = np.linalg.norm(np.gradient(position, t, axis=0), axis=1)
        for k in range(detected[0], len(t)):
            window = (t >= t[k]) & (t <= t[k] + rest_window_s)
            if t[k] + rest_window_s > t[-1]:
                break
            if np.all(speed[window] <= rest_speed_m_s):
                stop_ms = round(1e3 * (t[k] - onset_s), 9)
                break
    return judged({"detect_ms": float(detect_ms), "stop_ms": float(stop_ms)},
                  {"detect_ms": DETECT_MS_MAX, "stop_ms": STOP_MS_MAX})


def platform_point(results: np.ndarray, point_P_m) -> np.ndarray:
    """World position of a point fixed in the platform frame, (n, 3), from the plant's pose
    (R_BP = Rz(yaw) Ry(pitch) Rx(roll), docs/conventions.md)."""
    pose = _columns(results, "plant.pose", LEGS)
    roll, pitch, yaw = pose[:, 3], pose[:, 4], pose[:, 5]
    cr, sr, cp, sp, cy, sy = (np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch),
                              np.cos(yaw), np.sin(yaw))
    R = np.stack([
        np.stack([cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr], axis=-1),
        np.stack([sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr], axis=-1),
        np.stack([-sp, cp * sr, cp * cr], axis=-1)], axis=1)
    return pose[:, :3] + R @ np.asarray(point_P_m, dtype=float)


def compliant_estimate(results: np.ndarray, force_off_s: float) -> dict:
    """The force estimate while complying and after the release (issue 16).

    ``compliant_force_error_pct``: mean of |F_est − F_true| / |F_true| over the COMPLIANT
    samples from `COMPLIANT_SETTLE_S` after entering COMPLIANT until `force_off_s`, when
    the load starts to leave (during its ramp to 0 the ratio has no meaning);
    ``release_residual_N``: the largest |F_est| from `RELEASE_SETTLE_S` after the last
    sample with a true force to the end of the run (NaN if the run ends before).
    """
    t = results["time"]
    estimate = _columns(results, "controller.wrench_est", (1, 2, 3))
    true = _columns(results, "plant.true_wrench", (1, 2, 3))
    compliant = results["controller.mode"].astype(int) == MODE_COMPLIANT
    if not compliant.any():
        raise ValueError("compliant figures: the controller never entered COMPLIANT")
    entered_s = float(t[np.flatnonzero(compliant)[0]])
    window = compliant & (t >= entered_s + COMPLIANT_SETTLE_S - 1e-12) & (t < force_off_s)
    true_N = np.linalg.norm(true, axis=1)
    window &= true_N > 0.0
    if not window.any():
        raise ValueError(f"compliant figures: no COMPLIANT sample between "
                         f"{entered_s + COMPLIANT_SETTLE_S} s and {force_off_s} s")
    error = np.linalg.norm(estimate - true, axis=1)[window] / true_N[window]
    gone_s = float(t[np.flatnonzero(true_N > 0.0)[-1]])
    after = t >= gone_s + RELEASE_SETTLE_S - 1e-12
    # NaN (a failed check) when the run ends before that: a shortened run
    residual_N = float(np.max(np.linalg.norm(estimate[after], axis=1))) if after.any() \
        else float("nan")
    return {"compliant_force_error_pct": 100.0 * float(np.mean(error)),
            "release_residual_N": residual_N}


def comply(results: np.ndarray, force_on_s: float, force_off_s: float, force_N: list,
           point_P_m: list = (0.0, 0.0, 0.0)) -> dict:
    """Angle between the pushed point's motion while the force acts and the force, and the
    platform's distance from its start pose at the end of the run (goal of comply_*), and the
    estimate's figures of `compliant_estimate`.

    The pushed point is `point_P_m` in the platform frame (the scenario's ``ext_point``).
    """
    t = results["time"]
    if t[-1] <= force_on_s:
        raise ValueError(f"the run ends at {t[-1]} s, before the force starts at {force_on_s} s")
    contact = platform_point(results, point_P_m)
    position = _columns(results, "plant.pose", (1, 2, 3))
    start = int(np.searchsorted(t, force_on_s))
    end = int(np.searchsorted(t, force_off_s)) - 1
    moved = contact[end] - contact[start]
    force = np.asarray(force_N, dtype=float)
    cosine = float(moved @ force / (np.linalg.norm(moved) * np.linalg.norm(force) + 1e-300))
    direction_deg = float(np.degrees(np.arccos(np.clip(cosine, -1.0, 1.0))))
    return_mm = 1e3 * float(np.linalg.norm(position[-1] - position[start]))
    return judged({"direction_error_deg": direction_deg, "return_error_mm": return_mm,
                   "moved_mm": 1e3 * float(np.linalg.norm(moved)),
                   **compliant_estimate(results, force_off_s)},
                  {"direction_error_deg": DIRECTION_ERROR_DEG_MAX,
                   "return_error_mm": RETURN_ERROR_MM_MAX,
                   "compliant_force_error_pct": COMPLIANT_FORCE_ERROR_PCT_MAX,
                   "release_residual_N": RELEASE_RESIDUAL_N_MAX})


def wrench_bodies(results: np.ndarray, windows_s: list, names: list,
                  length_m: float) -> dict:
    """Per load (one window of the record each, `names` naming them): the largest and the
    mean of |w_est − w_true| / |w_true| over the window, in %, with the wrench's moment rows
    divided by `length_m` (force and moment in one norm, as the condition number of G_u
    scales them). Every load's largest error within `WRENCH_BODIES_ERROR_PCT_MAX`; NaN for
    a window past the run's end."""
    if len(windows_s) != len(names):
        raise ValueError(f"wrench_bodies: {len(windows_s)} windows but {len(names)} names")
    t = results["time"]
    scale = np.array([1.0, 1.0, 1.0, 1.0 / length_m, 1.0 / length_m, 1.0 / length_m])
    estimate = _columns(results, "controller.wrench_est", LEGS) * scale
    true = _columns(results, "plant.true_wrench", LEGS) * scale
    figures, limits = {}, {}
    for name, (start_s, end_s) in zip(names, windows_s):
        window = (t >= start_s - 1e-12) & (t <= end_s + 1e-12)
        limits[f"{name}_error_pct"] = WRENCH_BODIES_ERROR_PCT_MAX
        if not window.any():   # a shortened run: NaN, a failed check
            figures.update({f"{name}_error_pct": float("nan"),
                            f"{name}_mean_error_pct": float("nan"),
                            f"{name}_true_N": float("nan")})
            continue
        error = (np.linalg.norm(estimate[window] - true[window], axis=1)
                 / np.linalg.norm(true[window], axis=1))
        figures[f"{name}_error_pct"] = 100.0 * float(np.max(error))
        figures[f"{name}_mean_error_pct"] = 100.0 * float(np.mean(error))
        figures[f"{name}_true_N"] = float(np.linalg.norm(true[window][:, :3], axis=1).mean())
    return judged(figures, limits)


FIGURES: dict[str, Callable[..., dict]] = {
    "tracking": tracking, "id_check": id_check, "wrench_static": wrench_static,
    "collision": collision, "comply": comply, "wrench_bodies": wrench_bodies,
}


def _option_problem(name: str, value, annotation: str) -> str | None:
    """What is wrong with option `name` = `value` of a kind whose parameter is annotated
    `annotation` (a string: the module uses postponed annotations), or None."""
    if value is None and "None" in annotation:
        return None
    number = isinstance(value, (int, float)) and not isinstance(value, bool)
    if "float" in annotation and number:
        return None if np.isfinite(value) else f"must be finite, got {value!r}"
    if annotation.startswith("int") and isinstance(value, int) and not isinstance(value, bool):
        return None
    if "str" in annotation and isinstance(value, str):
        return None
    if "list" in annotation and isinstance(value, list) and _finite_numbers(value):
        return None
    return f"must be {annotation.replace(' | None', '')}, got {value!r}"


def _finite_numbers(items: list) -> bool:
    """Every leaf of a (nested) list a finite number or a string."""
    return all(_finite_numbers(v) if isinstance(v, list) else isinstance(v, str) or
               isinstance(v, (int, float)) and not isinstance(v, bool) and bool(np.isfinite(v))
               for v in items)


def figures_problem(options: Mapping[str, object]) -> tuple[str, str] | None:
    """(key, what is wrong) with a scenario's ``[figures]`` table, or None: the kinds are
    known, every option is a parameter of the kind with a value of its type, and every
    parameter without a default is given. Checked when the scenario is loaded, so a typo
    stops the run before its first step."""
    options = dict(options)
    kind = options.pop("kind", None)
    also = options.pop("also", [])
    if kind is None:
        return ("kind", "missing (the other options belong to a kind)") if options else None
    if not isinstance(kind, str) or kind not in FIGURES:
        return "kind", f"{kind!r} is not a figures kind; kinds: {', '.join(FIGURES)}"
    if not (isinstance(also, list) and all(isinstance(a, str) for a in also)):
        return "also", f"must be a list of kind names, got {also!r}"
    for extra in also:
        if extra not in FIGURES:   # strings, checked above
            return "also", f"{extra!r} is not a figures kind; kinds: {', '.join(FIGURES)}"
    parameters = dict(list(inspect.signature(FIGURES[kind]).parameters.items())[1:])
    for name, value in options.items():
        if name not in parameters:
            return name, (f"not an option of kind {kind!r} (its options: "
                          f"{', '.join(parameters)})")
        problem = _option_problem(name, value, str(parameters[name].annotation))
        if problem:
            return name, problem
    for name, parameter in parameters.items():
        if parameter.default is inspect.Parameter.empty and name not in options:
            return name, f"missing (kind {kind!r} needs it)"
    return None


def compute_figures(options: Mapping[str, object], results: np.ndarray) -> dict:
    """Figures of kind ``options["kind"]`` with the other options; ``{}`` without a kind.

    ``also = ["id_check", ...]`` adds those kinds' figures too (given only ``settle_s``);
    they are reported, their verdict is ``<kind>_passed`` and does not enter ``passed``.
    ``checks`` lists the kind's pass figures, each with its limit and verdict
    (`figure_checks`); ``passed`` is their conjunction. Figures that cannot be computed
    from these results (a signal not recorded, a run that ends before the settle time) give
    ``figures_error``, a failed ``figures`` check and ``passed = False``.
    """
    options = dict(options)
    kind = options.pop("kind", None)
    also = options.pop("also", [])
    if kind is None:
        return {}
    for name in [kind, *also]:
        if name not in FIGURES:
            raise KeyError(f"figures kind {name!r} unknown; kinds: {', '.join(FIGURES)}")
    try:
        figures = FIGURES[kind](results, **options)
        for extra in also:
            for key, value in FIGURES[extra](results, settle_s=options.get("settle_s", 0.0)).items():
                if key != "limits":
                    figures[f"{extra}_passed" if key == "passed" else key] = value
    except (KeyError, ValueError) as error:
        # e.g. a run shortened before the scenario's event: the run stands, the verdict fails
        figures = {"figures_error": str(error.args[0] if error.args else error), "passed": False}
    figures["checks"] = figure_checks(figures)
    figures.pop("limits", None)
    return figures
