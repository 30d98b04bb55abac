"""Plots a person can read: signals.png one axis per unit with the unit on it and the legend
beside the data, not over it."""
import numpy as np

from cosim.master.plots import signals_figure


def test_signals_get_one_axis_per_unit_and_legends_outside_the_data():
    n = 50
    names = {"plant.pose[1]": "m", "plant.pose[4]": "rad", "plant.true_wrench[1]": "N",
             "controller.tau_expected[1]": "N.m", "controller.mode": "mode",
             "bus.bus_ok": "true/false", "bus.error_count": "replies",
             "controller.pose_cmd[1]": "m"}
    kinds = {"controller.mode": np.int64, "bus.bus_ok": np.bool_, "bus.error_count": np.int64}
    results = np.zeros(n, dtype=[("time", float)] + [(k, kinds.get(k, float)) for k in names])
    results["time"] = np.arange(n) * 0.01
    results["plant.pose[1]"] = np.sin(results["time"])
    fig = signals_figure(results, names)
    axes = fig.axes
    labels = [ax.get_ylabel() for ax in axes]
    assert labels == ["[m]", "[rad]", "[N]", "[N.m]", "[mode]", "[true/false]", "[replies]"]
    assert [t.get_text() for t in axes[labels.index("[mode]")].get_yticklabels()][:2] == \
        ["TRACKING", "COLLISION_STOP"]
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    for ax in axes:
        legend = ax.get_legend()
        assert legend.get_window_extent(renderer).x0 >= ax.get_window_extent(renderer).x1
    metres = axes[0].get_legend().get_texts()
    assert [t.get_text() for t in metres] == ["plant.pose[1]", "controller.pose_cmd[1]"]
