"""The design cylinder check and the robot drawing."""
import json
import subprocess
import sys

import numpy as np
import pytest

from models.params import load_robot
from cosim.analysis.workspace import check_cylinder, cylinder_samples


def test_samples_fill_the_cylinder_uniformly():
    center = np.array([0.0, 0.0, 0.25])
    points = cylinder_samples(center, 0.08, 0.10, n_rings=5, n_heights=3)
    radius = np.hypot(points[:, 0], points[:, 1])
    assert radius.max() == pytest.approx(0.04)
    assert points[:, 2].min() == pytest.approx(0.20) and points[:, 2].max() == pytest.approx(0.30)
    # About uniform in area: each ring's share of samples is close to its annulus' share.
    rings = np.round(radius / 0.008).astype(int)
    for ring in range(1, 5):
        annulus_share = ((ring + 0.5) ** 2 - (ring - 0.5) ** 2) / 5.5 ** 2
        assert np.mean(rings == ring) == pytest.approx(annulus_share, rel=0.1)


def test_default_design_reaches_its_cylinder():
    report = check_cylinder(load_robot())
    assert report.failures == []
    assert report.cylinder_reachable
    assert 1.0 <= report.max_cond_Gu <= load_robot()["workspace.max_cond_Gu"]
    assert 0.0 < report.gci <= 1.0


def test_a_too_short_rod_fails_the_check_and_names_the_pose():
    report = check_cylinder(load_robot(overrides={"geometry.rod_length": 0.12}), n_rings=2,
                            n_heights=3)
    assert not report.cylinder_reachable
    assert report.failures and " m: " in report.failures[0]


def test_cli_writes_plot_and_json(tmp_path):
    subprocess.run([sys.executable, "-m", "rss6.cli", "workspace", "--out", str(tmp_path)],
                   check=True, capture_output=True)
    figures = json.loads((tmp_path / "workspace.json").read_text())
    assert {"cylinder_reachable", "max_cond_Gu", "gci"} <= figures.keys()
    assert (tmp_path / "workspace.png").stat().st_size > 10_000
    subprocess.run([sys.executable, "-m", "rss6.cli", "draw", "--out", str(tmp_path / "r.png"),
                    "--pose", "0.01", "0", "0.24", "0", "0.05", "0"], check=True, capture_output=True)
    assert (tmp_path / "r.png").stat().st_size > 10_000
