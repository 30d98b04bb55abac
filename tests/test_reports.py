"""report.html of a run, a sweep and an analysis, loaded in headless Chromium; the animation's
frames and length from the run's length and --speed."""
import csv
import json
import subprocess
import sys

import imageio_ffmpeg
import numpy as np
import pytest
from PIL import Image

from chromium import CHROMIUM, Chromium
from cosim import SimulationError, run_scenario
from cosim.master.html_page import format_value
from cosim.master.paths import DEFAULT_SYSTEM, resolve_scenario
from cosim.master.results import read_results
from cosim.master.run_report import check_rows, verdict_banner, write_run_report
from rss6.animate import DEFAULT_FPS, frame_times
from rss6.cli import main as rss6_main
from test_sweep_cli import STUDY as PROBE_STUDY     # a study of cheap probe runs

RUN_STOP_S = 1.2          # comply_platform's push starts at 0.8 s
SPEED = 2.0               # the report's animation: twice as fast as simulated

needs_browser = pytest.mark.skipif(
    not CHROMIUM.is_file(),
    reason=f"{CHROMIUM} is missing (`make test` installs Debian's chromium as root)")


def rss6(*args):
    return subprocess.run([sys.executable, "-m", "rss6.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """A shortened comply_platform run, animated at SPEED into its own folder."""
    out = tmp_path_factory.mktemp("run") / "comply_platform"
    run_scenario(resolve_scenario("comply_platform"), out,
                 sets={"scenario.stop_time_s": str(RUN_STOP_S)})
    done = rss6("animate", out, "--speed", SPEED, "--no-progress")   # as a user calls it
    assert done.returncode == 0, done.stderr
    return out


@pytest.fixture(scope="module")
def browser():
    if not CHROMIUM.is_file():
        pytest.skip(f"{CHROMIUM} is missing (`make test` installs Debian's chromium as root)")
    with Chromium() as chromium:
        yield chromium


def recorded_span_s(folder):
    time_s = read_results(folder / "results.npy")["time"]
    return float(time_s[-1] - time_s[0])


def page_facts(browser, path, screenshot):
    """Load the page; return its console errors, images' natural widths, the video's
    duration (None without one) and the first line; a screenshot is written."""
    browser.load(path)
    widths = browser.evaluate("Promise.all([...document.images].map(i => i.decode()"
                              ".then(() => i.naturalWidth, () => 0)))")
    duration = browser.evaluate("""new Promise(resolve => {
        const video = document.querySelector('video');
        if (!video) return resolve(null);
        if (video.readyState >= 1) return resolve(video.duration);
        video.addEventListener('loadedmetadata', () => resolve(video.duration));
        video.addEventListener('error', () => resolve(-1)); })""")
    first_line = browser.evaluate("document.querySelector('.banner').textContent")
    browser.screenshot(screenshot)
    with Image.open(screenshot) as shot:
        assert shot.width >= 800 and shot.height >= 600
    return browser.console_errors(), widths, duration, first_line


def table_cells(browser, table):
    """The text of each body row's cells of the `table` (a CSS selector)."""
    return browser.evaluate(f"[...document.querySelectorAll('{table} tbody tr')]"
                            ".map(r => [...r.cells].map(c => c.textContent))")


def test_frame_times_last_the_span_over_the_speed():
    times = frame_times(0.0, 5.0, 2.0, 15)
    assert len(times) == 38 and np.allclose(np.diff(times), 2.0 / 15) and times[0] == 0.0
    assert len(frame_times(1.0, 1.0, 1.0, 15)) == 1           # a single record: one frame


def test_animation_frames_and_duration_follow_the_run_and_speed(run_dir, tmp_path):
    span_s = recorded_span_s(run_dir)
    assert span_s == pytest.approx(RUN_STOP_S, abs=0.005)     # records every 5 ms
    fps = DEFAULT_FPS[".mp4"]
    frames, seconds = imageio_ffmpeg.count_frames_and_secs(str(run_dir / "animation.mp4"))
    assert frames == round(fps * span_s / SPEED)
    assert seconds == pytest.approx(frames / fps, abs=1e-3)
    gif = tmp_path / "fast.gif"
    assert rss6_main(["animate", str(run_dir), "--out", str(gif), "--speed", "4", "--fps", "20",
                      "--no-progress"]) == 0
    with Image.open(gif) as image:
        durations_ms = []
        for index in range(image.n_frames):
            image.seek(index)
            durations_ms.append(image.info["duration"])
    assert len(durations_ms) == round(20 * span_s / 4)
    assert sum(durations_ms) == pytest.approx(1e3 * span_s / 4, abs=50.0)
    assert not (run_dir / "animation.gif").exists()           # --out elsewhere: report unchanged


@pytest.mark.parametrize("args, message", [
    (["--speed", "0"], "--speed must be a positive number"),
    (["--speed", "nan"], "--speed must be a positive number"),
    (["--out", "x.avi"], "the animation is .mp4 or .gif"),
    (["--out", "x.gif", "--fps", "15"], "its rate divides 100"),
])
def test_bad_animate_input_is_one_line_before_rendering(run_dir, args, message, capsys):
    assert rss6_main(["animate", str(run_dir), *args]) == 2
    stderr = capsys.readouterr().err
    assert message in stderr and len(stderr.strip().splitlines()) == 1


def test_animate_refuses_a_folder_without_results(tmp_path, capsys):
    assert rss6_main(["animate", str(tmp_path)]) == 2
    assert "no results.npy or results.csv" in capsys.readouterr().err


@needs_browser
def test_run_report_loads_with_images_video_and_the_summary_checks(run_dir, browser, tmp_path):
    summary = json.loads((run_dir / "summary.json").read_text())
    errors, widths, duration, first_line = page_facts(browser, run_dir / "report.html",
                                                      tmp_path / "run.png")
    assert errors == []
    assert len(widths) == len(list(run_dir.glob("*.png"))) >= 2 and min(widths) > 0
    fps = DEFAULT_FPS[".mp4"]
    assert duration == pytest.approx(recorded_span_s(run_dir) / SPEED, abs=1.0 / fps)
    assert first_line == verdict_banner(summary)[1]
    cells = table_cells(browser, "#checks")
    assert [(row[0], row[2], row[3], row[5]) for row in cells] == [
        (c["name"], format_value(c["value"]), format_value(c["limit"]),
         "pass" if c["passed"] else "FAIL") for c in summary["checks"]]
    assert len(cells) == len(check_rows(summary))
    verdicts = browser.evaluate("[...document.querySelectorAll('#checks td.pass, #checks td.fail')]"
                                ".map(c => c.className)")
    assert verdicts == ["pass" if c["passed"] else "fail" for c in summary["checks"]]
    fmus = table_cells(browser, "#fmus")
    assert [(row[0], row[3]) for row in fmus] == [(name, fmu["guid"])
                                                  for name, fmu in summary["fmus"].items()]


@needs_browser
def test_failed_run_report_says_so_first(stubs, tmp_path, browser):
    scenario = tmp_path / "loop.toml"
    scenario.write_text(f'description = "stub loop"\nsystem = "{DEFAULT_SYSTEM}"\n'
                        'stop_time_s = 0.02\n[record]\ninterval_s = 0.002\n'
                        'signals = ["plant.pose[1]"]\n')
    out = tmp_path / "failed"
    with pytest.raises(SimulationError):
        run_scenario(scenario, out, sets={"plant.fail_at_s": "0.005"}, swaps=stubs)
    errors, widths, duration, first_line = page_facts(browser, out / "report.html",
                                                      tmp_path / "failed.png")
    assert errors == [] and duration is None
    summary = json.loads((out / "summary.json").read_text())
    assert first_line == f"This run FAILED at t = 0.005 s (plant): {summary['error']}"
    summary.update(interrupted_at_s=0.004)                 # as an interrupted run says it
    summary.pop("error")
    (out / "summary.json").write_text(json.dumps(summary))
    write_run_report(out)
    browser.load(out / "report.html")
    assert browser.evaluate("document.querySelector('.banner').textContent").startswith(
        "This run was INTERRUPTED at t = 0.004 s")


@needs_browser
def test_sweep_report_loads_with_its_plots_and_every_run(tmp_path, browser):
    from rss6.sweep import write_outputs
    from cosim.sweep.runner import run_study
    from cosim.sweep.study import load_study

    study_file = tmp_path / "probe.toml"
    study_file.write_text(PROBE_STUDY.replace("samples = 4", "samples = 2"))   # 4 runs
    out = tmp_path / "sweep"
    study = load_study(study_file)
    report, plots, page = write_outputs(study, run_study(study, out), out)
    errors, widths, duration, first_line = page_facts(browser, page, tmp_path / "sweep.png")
    assert errors == [] and duration is None
    assert len(widths) == len(plots) == 2 and min(widths) > 0
    assert first_line == "all 4 runs succeeded" and report["runs"] == 4
    with (out / "results.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    cells = table_cells(browser, "#runs")
    assert [row[0] for row in cells] == [row["run_id"] for row in rows]
    overshoot = [float(row["overshoot_pct"]) for row in rows]
    assert [row[4] for row in cells] == [format_value(v) for v in overshoot]
    assert table_cells(browser, "#figures")[0][:2] == ["overshoot_pct", "4"]


@needs_browser
def test_analysis_report_loads_with_bode_root_locus_and_maps(tmp_path, browser, monkeypatch):
    from rss6 import analyse as cli

    # the real `rss6 analyse` on coarse stability maps (the full grids take minutes)
    monkeypatch.setattr(cli, "SERVO_MAP_P_REGISTERS", np.array([16, 64, 128]))
    monkeypatch.setattr(cli, "SERVO_MAP_DELAYS_S", np.array([0.0, 0.02]))
    monkeypatch.setattr(cli, "IMPEDANCE_MAP_STIFFNESS_FACTORS", np.array([0.5, 2.0]))
    monkeypatch.setattr(cli, "IMPEDANCE_MAP_DAMPING_RATIOS", np.array([0.4, 1.0]))
    out = tmp_path / "analysis"
    assert rss6_main(["analyse", "--out", str(out)]) == 0
    figures = json.loads((out / "analysis.json").read_text())
    errors, widths, duration, first_line = page_facts(browser, out / "report.html",
                                                      tmp_path / "analysis.png")
    assert errors == [] and duration is None
    assert len(widths) == len(list(out.glob("*.png"))) and min(widths) > 0
    captions = browser.evaluate("[...document.querySelectorAll('figcaption')]"
                                ".map(c => c.textContent)")
    for name in ("servo_bode.png", "servo_root_locus.png", "servo stability map",
                 "impedance stability maps"):
        assert name in captions
    passed = figures["sim_agreement"]["passed"]
    assert first_line.startswith(f"agreement with simulation: {'passed' if passed else 'FAILED'}")
    rows = table_cells(browser, "table")   # report.md's one table
    assert [row[0] for row in rows] == figures["impedance"]["axes"]


@needs_browser
def test_run_report_signal_viewer_plots_every_recorded_signal(run_dir, browser):
    names = [n for n in read_results(run_dir / "results.npy").dtype.names if n != "time"]
    browser.load(run_dir / "report.html")
    labels = browser.evaluate("[...document.querySelectorAll('#signal-picker label')]"
                              ".map(l => l.textContent.trim())")
    assert [label.split(" [")[0] for label in labels] == names
    assert "plant.pose[1] [m]" in labels and "plant.ext_force[1] [N]" in labels
    panels = "document.querySelectorAll('#signal-panels canvas').length"
    assert browser.evaluate(panels) == 2                     # pose [m], forces [N]
    browser.evaluate("[...document.querySelectorAll('#signal-picker input')]"
                     ".find(b => b.parentElement.textContent.trim() === 'plant.joint_angle[1] [rad]')"
                     ".click()")
    assert browser.evaluate(panels) == 3                     # and a panel in rad
    inked = browser.evaluate("""[...document.querySelectorAll('#signal-panels canvas')].map(c => {
        const pixels = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
        let inked = 0; for (let i = 3; i < pixels.length; i += 4) inked += pixels[i] > 0;
        return inked; })""")
    assert min(inked) > 2000                                 # axes, labels and curves drawn
    assert browser.console_errors() == []
