"""Scenario input signals: each kind's shape, and errors naming the bad key."""
import pytest
from numpy.testing import assert_allclose

from cosim.master.signals import make_signal


def values(spec, times):
    signal = make_signal(spec)
    return [signal(t) for t in times]


def test_shapes():
    times = [0.0, 0.5, 1.0, 1.5, 2.0, 3.0]
    assert values({"kind": "constant", "value": 2.5}, times) == [2.5] * 6
    assert values({"kind": "step", "at_s": 1.0, "after": 3.0, "before": -1.0}, times) == \
        [-1.0, -1.0, 3.0, 3.0, 3.0, 3.0]
    assert_allclose(values({"kind": "ramp", "start_s": 1.0, "end_s": 2.0, "to": 4.0}, times),
                    [0.0, 0.0, 0.0, 2.0, 4.0, 4.0])
    assert values({"kind": "pulse", "start_s": 0.5, "width_s": 1.0, "amplitude": 2.0,
                   "base": 1.0}, times) == [1.0, 3.0, 3.0, 1.0, 1.0, 1.0]
    assert_allclose(values({"kind": "sine", "amplitude": 2.0, "omega_rad_s": 3.141592653589793,
                            "offset": 1.0}, times), [1.0, 3.0, 1.0, -1.0, 1.0, 1.0], atol=1e-12)
    assert_allclose(values({"kind": "table", "times_s": [0.0, 2.0], "values": [0.0, 4.0]},
                           times), [0.0, 1.0, 2.0, 3.0, 4.0, 4.0])
    assert values({"kind": "table", "times_s": [0.0, 1.0], "values": [5.0, 7.0],
                   "interpolation": "hold"}, times) == [5.0, 5.0, 7.0, 7.0, 7.0, 7.0]


@pytest.mark.parametrize("spec, message", [
    ({"kind": "wave"}, "kind must be one of"),
    ({"kind": "step", "at_s": 1.0}, "lacks key\\(s\\) after"),
    ({"kind": "pulse", "start_s": 0, "width_s": 1, "amplitude": 1, "hight": 2}, "unknown key\\(s\\) hight"),
    ({"kind": "ramp", "start_s": 2.0, "end_s": 1.0, "to": 1.0}, "end_s > start_s"),
    ({"kind": "table", "times_s": [0.0, 0.0], "values": [1.0, 2.0]}, "increase strictly"),
    ({"kind": "constant", "value": "ten"}, "must be a number"),
])
def test_errors_name_the_problem(spec, message):
    with pytest.raises(ValueError, match=message):
        make_signal(spec)
