"""Predicted against simulated step responses: overshoot within 5 points, settling within 15 %.

The impedance part runs the co-simulation master on ``impedance_step.toml`` (a step force
along x at the platform centre) and compares with the impedance loop model.

The servo part steps one servo's goal position on the plant's own stepping interface
(``models.plant.Rss6PlantSim``, no FMI) at the home pose and compares with
``servo_closed_loop`` at that leg's load inertia. Settling is measured to a 5 % band: on a
100-tick step the 2 % band is 2 ticks, the size of the present position's quantisation plus
the Coulomb friction's dead band (about 0.7 tick), which the linear model leaves out.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import control as ct
import numpy as np

from cosim.analysis import AnalysisError
from cosim.analysis.impedance_loop import (axis_impedances, bus_delays,
                                           simulate_impedance_response)
from cosim.analysis.inertia import actuator_inertia_kgm2
from cosim.analysis.servo_loop import servo_closed_loop
from controller.core import ControllerCore
from models.mx64 import MotorConstants, ServoConstants
from models.params import RobotParams

OVERSHOOT_TOLERANCE_POINTS = 5.0
SETTLING_TOLERANCE_FRACTION = 0.15
SETTLING_BAND_FRACTION = 0.05


@dataclass(frozen=True)
class StepComparison:
    """A predicted and a simulated step response and their figures.

    Attributes
    ----------
    time_s, predicted, simulated : ndarray
        Time after the step and both responses, in the step's units.
    predicted_overshoot_percent, simulated_overshoot_percent : float
    predicted_settling_s, simulated_settling_s : float
        Settling to ``SETTLING_BAND_FRACTION`` of the step.
    passed : bool
        Overshoot within ``OVERSHOOT_TOLERANCE_POINTS`` points and settling time within
        ``SETTLING_TOLERANCE_FRACTION`` of the prediction.
    """

    time_s: np.ndarray
    predicted: np.ndarray
    simulated: np.ndarray
    predicted_overshoot_percent: float
    simulated_overshoot_percent: float
    predicted_settling_s: float
    simulated_settling_s: float
    passed: bool

    def figures(self) -> dict:
        """The scalar figures, for analysis.json."""
        return {"predicted_overshoot_percent": self.predicted_overshoot_percent,
                "simulated_overshoot_percent": self.simulated_overshoot_percent,
                "predicted_settling_time_s": self.predicted_settling_s,
                "simulated_settling_time_s": self.simulated_settling_s,
                "passed": self.passed}


def compare_steps(time_s: np.ndarray, predicted: np.ndarray, simulated: np.ndarray,
                  step: float) -> StepComparison:
    """Overshoot and settling of two responses to the same step of size ``step``."""
    if predicted.shape != time_s.shape or simulated.shape != time_s.shape:
        raise AnalysisError("compare_steps: time_s, predicted and simulated must have one shape")
    infos = [ct.step_info(response, time_s, final_output=step,
                          SettlingTimeThreshold=SETTLING_BAND_FRACTION)
             for response in (predicted, simulated)]
    overshoot = [float(info["Overshoot"]) for info in infos]
    settling = [float(info["SettlingTime"]) for info in infos]
    passed = (abs(overshoot[1] - overshoot[0]) <= OVERSHOOT_TOLERANCE_POINTS
              and abs(settling[1] - settling[0]) <= SETTLING_TOLERANCE_FRACTION * settling[0])
    return StepComparison(time_s, predicted, simulated, overshoot[0], overshoot[1],
                          settling[0], settling[1], bool(passed))


def simulate_servo_step(robot: RobotParams, leg: int, step_ticks: int, hold_s: float,
                        window_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Step one servo's goal on the plant at home; present position change after the step.

    The robot first holds for ``hold_s`` (gravity settles), then goal ``leg`` (0-based) steps
    by ``step_ticks``. The plant is stepped at the servo's PID period.

    Returns
    -------
    time_s, response_ticks : ndarray
        Time after the step (first sample one period after it) and present position minus
        its value before the step.
    """
    from models.plant import Rss6PlantSim        # the plant imports exudyn: only here

    servo = ServoConstants.from_robot(robot)
    period_s = servo.pid_period_s
    plant = Rss6PlantSim(robot)
    plant.setup(robot.home_pose)
    name = f"dxl_goal_position[{leg + 1}]"
    present = f"dxl_present_position[{leg + 1}]"
    n_hold, n_window = int(round(hold_s / period_s)), int(round(window_s / period_s))
    for k in range(n_hold):
        plant.do_step(k * period_s, period_s)
    before = float(plant.get(present))
    plant.set(name, int(plant.get(name)) + step_ticks)
    response = np.empty(n_window)
    for k in range(n_window):
        plant.do_step((n_hold + k) * period_s, period_s)
        response[k] = plant.get(present)
    return np.arange(1, n_window + 1) * period_s, response - before


def servo_step_agreement(robot: RobotParams, leg: int = 0, step_ticks: int = 100,
                         hold_s: float = 0.3, window_s: float = 0.6) -> StepComparison:
    """Predicted (``servo_closed_loop`` at the leg's home inertia) against simulated step."""
    motor, servo = MotorConstants.from_robot(robot), ServoConstants.from_robot(robot)
    if abs(servo.kp_pwm_per_tick * step_ticks) >= servo.pwm_full_scale:
        raise AnalysisError(f"servo_step_agreement: step_ticks {step_ticks} saturates the PID "
                            "output at the first sample; the linear model does not hold")
    core = ControllerCore(robot, include_rotor_inertia=False)
    load_inertia = actuator_inertia_kgm2(core, robot.home_pose)[leg, leg]
    time_s, simulated = simulate_servo_step(robot, leg, step_ticks, hold_s, window_s)
    closed = servo_closed_loop(motor, servo, load_inertia)
    predicted = ct.step_response(closed, np.concatenate([[0.0], time_s])).outputs[1:] \
        * step_ticks
    return compare_steps(time_s, np.asarray(predicted).ravel(), simulated, float(step_ticks))


IMPEDANCE_SCENARIO = Path(__file__).with_name("impedance_step.toml")
COLLISION_STOP_MODE, COMPLIANT_MODE = 1, 2     # controller `mode` output (docs/controller.md)


def impedance_step_agreement(robot: RobotParams, out_dir: Path | None = None,
                             stop_time_s: float | None = None,
                             algorithm: str = "gauss-seidel") -> StepComparison:
    """Co-simulated against predicted response of the platform to a step force along x.

    Runs ``impedance_step.toml`` through the master (controller, bus and plant FMUs; the
    plant without Coulomb friction, which the linear model leaves out) with the coupling
    scheme `algorithm`, and predicts the same run with :func:`simulate_impedance_response`
    and that scheme's delays, with the stop and the impedance layer engaged where the
    co-simulated controller entered COLLISION_STOP and COMPLIANT (the force monitor's
    thresholds and timers are not part of the linear model). Both responses start at the
    force step.
    """
    from cosim.master.runner import run_scenario        # the master loads FMUs: only here
    from cosim.master.scenario import load_scenario

    scenario = load_scenario(IMPEDANCE_SCENARIO)
    signal = next(s for s in scenario.signals if s["target"] == "plant.ext_force[1]")
    force_N, onset_s = float(signal["after"]), float(signal["at_s"])
    sets = {"scenario.algorithm": algorithm}
    if stop_time_s is not None:
        sets["scenario.stop_time_s"] = str(stop_time_s)
    summary = run_scenario(IMPEDANCE_SCENARIO, out_dir, sets=sets)
    results = np.load(Path(out_dir) / "results.npy")
    time_s = results["time"]
    onset = int(np.argmax(time_s >= onset_s - 1e-9))
    mode = results["controller.mode"]
    stopped, compliant = (np.nonzero(mode == value)[0]
                          for value in (COLLISION_STOP_MODE, COMPLIANT_MODE))
    if compliant.size == 0 or stopped.size == 0:
        raise AnalysisError("impedance_step_agreement: the controller never stopped and "
                            "became COMPLIANT")
    period_s = float(robot["bus.control_period_s"])
    if abs((time_s[1] - time_s[0]) - period_s) > 1e-9:
        raise AnalysisError("impedance_step_agreement: the scenario must record every "
                            f"control period ({period_s} s)")
    motor, servo = MotorConstants.from_robot(robot), ServoConstants.from_robot(robot)
    delays = bus_delays(robot, algorithm, summary["steps_s"]["plant"])
    axis = axis_impedances(robot, robot.home_pose)[0]
    force = np.full(len(time_s) - onset, force_N)
    # A recorded row holds the outputs as they were at its time, i.e. of the controller step
    # one period earlier (docs/master.md): that step is the first one in the new mode.
    predicted = simulate_impedance_response(motor, servo, axis, delays.command_s,
                                            delays.measurement_periods, period_s, force,
                                            int(stopped[0]) - 1 - onset,
                                            int(compliant[0]) - 1 - onset)
    simulated = results["plant.pose[1]"][onset:] - results["plant.pose[1]"][onset - 1]
    return compare_steps(time_s[onset:] - time_s[onset], predicted, simulated,
                         force_N / axis.stiffness)
