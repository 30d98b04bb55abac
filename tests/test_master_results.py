"""Results files and regression comparison."""
import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from cosim.master.errors import ScenarioError
from cosim.master.results import compare, decimate, read_results, write_csv, write_npy


def sample(n=101, shift=0.0):
    t = np.linspace(0.0, 1.0, n)
    data = np.zeros(n, dtype=[("time", float), ("plant.pose[1]", float), ("controller.mode", np.int64),
                              ("bus.bus_ok", np.bool_)])
    data["time"] = t
    data["plant.pose[1]"] = 0.01 * np.sin(2 * np.pi * t) + shift * (t >= 0.5)
    data["controller.mode"] = (t > 0.7).astype(int)
    data["bus.bus_ok"] = True
    return data


def test_csv_and_npy_round_trip(tmp_path):
    data = sample()
    from_csv = read_results(write_csv(data, tmp_path / "r.csv"))
    from_npy = read_results(write_npy(data, tmp_path / "r.npy"))
    assert from_csv.dtype.names == data.dtype.names
    for name in data.dtype.names:
        assert_allclose(from_csv[name].astype(float), data[name].astype(float), rtol=0, atol=0)
    assert_array_equal(from_npy, data)
    assert from_npy.dtype == data.dtype


def test_compare_reports_signal_and_time_of_a_real_change():
    reference = sample()
    assert compare(sample(), reference) == []
    differences = compare(sample(shift=1e-4), reference, {"default_abs": 1e-6, "default_rel": 1e-3})
    assert [d.signal for d in differences] == ["plant.pose[1]"]
    assert differences[0].first_time_s == pytest.approx(0.5)
    assert differences[0].max_error == pytest.approx(1e-4)
    # a per-signal tolerance above the change accepts it
    assert compare(sample(shift=1e-4), reference,
                   {"signals": {"plant.pose[1]": 2e-4}}) == []


def test_compare_a_shortened_run_against_the_reference_start_and_missing_signals():
    reference = sample()
    short = sample()[:40]
    assert compare(short, reference) == []
    without = short[["time", "plant.pose[1]"]]
    differences = compare(without, reference)
    assert {d.signal for d in differences} == {"controller.mode", "bus.bus_ok"}
    assert "missing" in str(differences[0])


def test_decimate_keeps_the_grid():
    data = sample(1001)
    small = decimate(data, 0.01)
    assert_allclose(small["time"], np.linspace(0.0, 1.0, 101), atol=1e-12)


def test_bad_result_files(tmp_path):
    with pytest.raises(ScenarioError, match="no such result file"):
        read_results(tmp_path / "none.csv")
    (tmp_path / "x.txt").write_text("a")
    with pytest.raises(ScenarioError, match="not '.txt'"):
        read_results(tmp_path / "x.txt")
    (tmp_path / "nt.csv").write_text("a,b\n1,2\n")
    with pytest.raises(ScenarioError, match="no 'time' column"):
        read_results(tmp_path / "nt.csv")
