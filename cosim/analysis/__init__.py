"""Stability analysis of the servo PID loop and the impedance loop with python-control.

Modules: :mod:`~cosim.analysis.margins` (pure functions on python-control systems),
:mod:`~cosim.analysis.servo_loop` (MX-64T motor, gear and load under the discrete servo PID),
:mod:`~cosim.analysis.impedance_loop` (M, D, K per task-space axis on the closed servo loop,
sampled, with the bus delay), :mod:`~cosim.analysis.agreement` (predicted against simulated
step responses), :mod:`~cosim.analysis.report` and :mod:`~rss6.analyse` (``rss6
analyse``). See docs/analysis.md.
"""


class AnalysisError(ValueError):
    """An analysis input is malformed or outside what the model covers; the message says which."""

    exit_status = 2     # the command line's status for bad input (rss6.cli)
