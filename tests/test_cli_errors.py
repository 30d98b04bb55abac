"""One error policy for the command line, case by case (issue 14).

Every expected error is one line on stderr naming the file, key or value and what is
expected; exit status 2 for bad input and configuration (checked before step 0: nothing is
written), 1 for a run or comparison that failed (what was computed is kept); a traceback
only with --debug. Each row runs `rss6.cli.main` in this process (the console script calls
the same function); the pipe and --debug cases run the real command.
"""
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from cosim.master.paths import REFERENCE_DIR, SCENARIO_DIR
from rss6.cli import main
from cosim.master.paths import FMU_BUILD_DIR

SHORT = ["--set", "scenario.stop_time_s=0.01"]
REFERENCE = REFERENCE_DIR / "collision.csv"


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """Broken inputs: FMUs, result files, robot files, scenario and study files."""
    folder = tmp_path_factory.mktemp("bad")
    plant = FMU_BUILD_DIR / "Rss6Plant.fmu"
    data = plant.read_bytes()
    (folder / "truncated.fmu").write_bytes(data[: len(data) // 2])
    (folder / "text.fmu").write_text("not a zip\n")
    with zipfile.ZipFile(plant) as source:
        members = {name: source.read(name) for name in source.namelist()}
    for name, keep in (("no_description.fmu", lambda n: n != "modelDescription.xml"),
                       ("no_binary.fmu", lambda n: not n.startswith("binaries/"))):
        with zipfile.ZipFile(folder / name, "w") as target:
            for member, content in members.items():
                if keep(member):
                    target.writestr(member, content)
    with zipfile.ZipFile(folder / "bad_xml.fmu", "w") as target:
        for member, content in members.items():
            target.writestr(member, b"<fmiModelDescription" if member == "modelDescription.xml"
                            else content)
    reference = REFERENCE.read_text()
    (folder / "truncated.csv").write_text(reference[:3000])
    (folder / "empty.csv").write_text("")
    (folder / "letters.csv").write_text(reference.splitlines()[0] + "\n"
                                        + ",".join(["x"] * len(reference.splitlines()[0].split(",")))
                                        + "\n")
    np.save(folder / "whole.npy", np.zeros(3, dtype=[("time", float), ("a", float)]))
    (folder / "truncated.npy").write_bytes((folder / "whole.npy").read_bytes()[:90])
    differing = np.zeros(3, dtype=[("time", float), ("plant.pose[1]", float)])
    differing["time"] = [0.0, 0.01, 0.02]
    differing["plant.pose[1]"] = 1.0
    np.save(folder / "differs.npy", differing)
    (folder / "tolerances.toml").write_text("default_abs = -1.0\n")
    robot = (Path(__file__).parents[1] / "models" / "robot.toml").read_text()
    (folder / "robot.toml").write_text(robot.replace("p_gain_register = 64",
                                                     "p_gain_register = 100000"))
    (folder / "file").write_text("a file\n")
    circle = (SCENARIO_DIR / "track_circle.toml").read_text().replace(
        'system = "system.ssd"', f'system = "{SCENARIO_DIR / "system.ssd"}"')
    (folder / "typo_kind.toml").write_text(circle.replace('kind = "tracking"',
                                                          'kind = "trackin"'))
    (folder / "typo_option.toml").write_text(circle.replace("settle_s = 1.5", "settle = 1.5"))
    (folder / "tiny_step.toml").write_text(circle + "\n[components.plant]\nstep_s = 1e-10\n")
    (folder / "syntax.toml").write_text(circle + "\n[record\n")
    study = ('[study]\nname = "mixed"\nscenario = "track_circle"\n'
             '[parameters.m]\nset = "robot.inertia.platform.mass"\n')
    (folder / "mixed_scaled.toml").write_text(study + 'scale = true\nvalues = ["a", 1.1]\n')
    (folder / "mixed.toml").write_text(study + 'values = ["a", 1.1]\n')
    return folder


def run_row(argv, capsys):
    """(exit status, stdout, stderr) of ``rss6 ARGV`` in this process."""
    try:
        status = main([str(a) for a in argv])
    except SystemExit as exit:          # argparse's own usage errors
        status = exit.code
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def run_track_circle(*options):
    return ["run", "track_circle", "--no-progress", *SHORT, *options]


# (id, argv with {bad}/{out} placeholders, exit status, words the first stderr line names)
ROWS = [
    # --set scenario.*: the scenario file's schema
    ("stop-nan", run_track_circle("--set", "scenario.stop_time_s=nan"), 2,
     ["scenario.stop_time_s=nan", "finite"]),
    ("stop-inf", run_track_circle("--set", "scenario.stop_time_s=inf"), 2,
     ["scenario.stop_time_s=inf", "finite"]),
    ("stop-abc", run_track_circle("--set", "scenario.stop_time_s=abc"), 2,
     ["scenario.stop_time_s=abc", "must be a number"]),
    ("stop-negative", run_track_circle("--set", "scenario.stop_time_s=-1"), 2,
     ["scenario.stop_time_s=-1", "positive"]),
    ("stop-zero", run_track_circle("--set", "scenario.stop_time_s=0"), 2,
     ["scenario.stop_time_s=0", "positive"]),
    ("stop-below-a-step", run_track_circle("--set", "scenario.stop_time_s=0.0005"), 2,
     ["stop_time_s", "shorter than one step"]),
    ("stop-off-the-grid", run_track_circle("--set", "scenario.stop_time_s=0.0105"), 2,
     ["stop_time_s", "not a multiple of the base step"]),
    ("realtime-maybe", run_track_circle("--set", "scenario.realtime=maybe"), 2,
     ["scenario.realtime=maybe", "true or false"]),
    ("algorithm", run_track_circle("--set", "scenario.algorithm=newton"), 2,
     ["scenario.algorithm=newton", "gauss-seidel"]),
    ("scenario-key", run_track_circle("--set", "scenario.stoptime=1"), 2,
     ["scenario.stoptime=1", "unknown key"]),
    ("plant-step-tiny", run_track_circle("--set", "scenario.components.plant.step_s=1e-10"), 2,
     ["components.plant.step_s", "nanoseconds"]),
    ("plant-step-beyond-stop", run_track_circle("--set", "scenario.components.plant.step_s=0.5"),
     2, ["stop_time_s", "shorter than one step of plant"]),
    ("figures-kind", run_track_circle("--set", "scenario.figures.kind=trackin"), 2,
     ["figures.kind", "trackin"]),
    ("figures-option", run_track_circle("--set", "scenario.figures.settle=1"), 2,
     ["figures.settle", "not an option"]),
    ("record-interval", run_track_circle("--set", "scenario.record.interval_s=-0.01"), 2,
     ["record.interval_s", "positive"]),
    ("expect-modes", run_track_circle("--set", 'scenario.expect.modes=["TRACKNG"]'), 2,
     ["expect.modes", "TRACKNG"]),
    # --set component.parameter: the variable's type, the robot schema, the FMU's own checks
    ("servo-gain", run_track_circle("--set", "controller.servo.p_gain_register=100000"), 2,
     ["controller.servo.p_gain_register", "outside [0, 254]"]),
    ("servo-gain-fraction", run_track_circle("--set", "controller.servo.p_gain_register=1.5"),
     2, ["controller.servo.p_gain_register", "whole number"]),
    ("trajectory-kind", run_track_circle("--set", "controller.controller.trajectory.kind=spiral"),
     2, ["controller.controller.trajectory.kind", "spiral"]),
    ("slow-bus", run_track_circle("--set", "bus.baud_rate=12345"), 2,
     ["bus", "baud_rate = 12345", "longer than its control_period"]),
    ("read-mode-bus", run_track_circle("--set", "bus.read_mode=read", "--set",
                                       "bus.baud_rate=1000000"), 2,
     ["bus", "read_mode = read", "longer than its control_period"]),
    ("loss-rate", run_track_circle("--set", "bus.fault_loss_rate=2"), 2,
     ["bus", "fault_loss_rate"]),
    ("no-variable", run_track_circle("--set", "plant.no_such=1"), 2,
     ["plant.no_such", "no variable"]),
    ("output-as-parameter", run_track_circle("--set", "plant.pose[1]=1"), 2,
     ["plant.pose[1]", "not a parameter"]),
    ("real-nan", run_track_circle("--set", "plant.obstacle_radius=nan"), 2,
     ["plant.obstacle_radius", "finite"]),
    ("integer-abc", run_track_circle("--set", "plant.obstacle_kind=abc"), 2,
     ["plant.obstacle_kind", "whole number"]),
    ("boolean-maybe", run_track_circle("--set", "bus.serial_mode=maybe"), 2,
     ["bus.serial_mode", "true or false"]),
    ("overrides-json", run_track_circle("--set", "plant.robot_overrides={bad"), 2,
     ["robot_overrides", "not valid JSON"]),
    ("overrides-range", run_track_circle("--set", "plant.robot_overrides=inertia.platform.mass=-1"),
     2, ["inertia.platform.mass", "outside"]),
    ("robot-file-missing", run_track_circle("--set", "plant.robot_file=/no/such/robot.toml"), 2,
     ["/no/such/robot.toml", "not found"]),
    ("robot-file-bad", run_track_circle("--set", "plant.robot_file={bad}/robot.toml"), 2,
     ["robot.toml", "servo.p_gain_register", "outside"]),
    ("serial-device", run_track_circle("--set", "bus.serial_mode=true", "--set",
                                       "bus.serial_device=/no/such/tty"), 2,
     ["bus", "/no/such/tty"]),
    ("set-no-equals", run_track_circle("--set", "stop"), 2, ["--set 'stop'", "NAME=VALUE"]),
    ("set-no-component", run_track_circle("--set", ".x=1"), 2, ["--set .x=1", "component"]),
    # --swap: the FMU's zip, model description, binary and contract
    ("swap-missing", run_track_circle("--swap", "plant=/no/such.fmu"), 2,
     ["plant=/no/such.fmu", "no such FMU"]),
    ("swap-text", run_track_circle("--swap", "plant={bad}/text.fmu"), 2,
     ["text.fmu", "not a readable FMU zip"]),
    ("swap-truncated", run_track_circle("--swap", "plant={bad}/truncated.fmu"), 2,
     ["truncated.fmu", "not a readable FMU zip"]),
    ("swap-no-description", run_track_circle("--swap", "plant={bad}/no_description.fmu"), 2,
     ["no_description.fmu", "no modelDescription.xml"]),
    ("swap-bad-xml", run_track_circle("--swap", "plant={bad}/bad_xml.fmu"), 2,
     ["bad_xml.fmu", "modelDescription.xml unusable"]),
    ("swap-no-binary", run_track_circle("--swap", "plant={bad}/no_binary.fmu"), 2,
     ["no_binary.fmu", "binaries/linux64/Rss6Plant.so"]),
    ("swap-contract", run_track_circle("--swap", f"plant={FMU_BUILD_DIR / 'Trivial.fmu'}"), 2,
     ["plant", "refused before the first step"]),
    ("swap-role", run_track_circle("--swap", f"arm={FMU_BUILD_DIR / 'Trivial.fmu'}"), 2,
     ["--swap arm", "no such component"]),
    # --out
    ("out-file", run_track_circle("--out", "{bad}/file"), 2, ["{bad}/file", "is a file"]),
    ("out-under-file", run_track_circle("--out", "{bad}/file/run"), 2,
     ["{bad}/file/run", "cannot be written"]),
    ("out-unwritable", run_track_circle("--out", "/proc/rss6-run"), 2,
     ["/proc/rss6-run", "cannot be written"]),
    # scenario files
    ("scenario-missing", ["run", "no_such_scenario", *SHORT], 2,
     ["no_such_scenario.toml", "no such scenario"]),
    ("scenario-syntax", ["run", "{bad}/syntax.toml", *SHORT], 2,
     ["syntax.toml", "TOML syntax error"]),
    ("scenario-figures-kind", ["run", "{bad}/typo_kind.toml", *SHORT], 2,
     ["typo_kind.toml", "figures.kind", "trackin"]),
    ("scenario-figures-option", ["run", "{bad}/typo_option.toml", *SHORT], 2,
     ["typo_option.toml", "figures.settle", "not an option of kind 'tracking'"]),
    ("scenario-tiny-step", ["run", "{bad}/tiny_step.toml", *SHORT], 2,
     ["tiny_step.toml", "components.plant.step_s"]),
    # compare
    ("compare-truncated", ["compare", "{bad}/truncated.csv", REFERENCE], 2,
     ["truncated.csv", "truncated"]),
    ("compare-empty", ["compare", "{bad}/empty.csv", REFERENCE], 2, ["empty.csv", "empty"]),
    ("compare-letters", ["compare", "{bad}/letters.csv", REFERENCE], 2,
     ["letters.csv", "line 2", "not a number"]),
    ("compare-truncated-npy", ["compare", "{bad}/truncated.npy", REFERENCE], 2,
     ["truncated.npy", "not a readable .npy"]),
    ("compare-missing", ["compare", "{bad}/none.csv", REFERENCE], 2,
     ["none.csv", "no such result file"]),
    ("compare-scenario-tolerances", ["compare", REFERENCE, REFERENCE, "--tolerances",
                                     SCENARIO_DIR / "comply_platform.toml"], 0, []),
    ("compare-bad-tolerance", ["compare", REFERENCE, REFERENCE, "--tolerances",
                               "{bad}/tolerances.toml"], 2,
     ["tolerances.toml", "default_abs", "non-negative"]),
    ("compare-negative-abs", ["compare", REFERENCE, REFERENCE, "--abs", "-1"], 2,
     ["--abs -1", "non-negative"]),
    ("compare-differs", ["compare", "{bad}/differs.npy", REFERENCE], 1, None),
    # robot files and poses
    ("workspace-robot", ["workspace", "--robot", "{bad}/robot.toml", "--out", "{out}"], 2,
     ["robot.toml", "servo.p_gain_register"]),
    ("draw-robot", ["draw", "--robot", "{bad}/robot.toml", "--out", "{out}/robot.png"], 2,
     ["robot.toml", "servo.p_gain_register"]),
    ("analyse-robot", ["analyse", "--robot", "{bad}/robot.toml", "--out", "{out}"], 2,
     ["robot.toml", "servo.p_gain_register"]),
    ("draw-unreachable", ["draw", "--pose", "0", "0", "1", "0", "0", "0", "--out",
                          "{out}/robot.png"], 2, ["--pose 0 0 1 0 0 0", "UNREACHABLE"]),
    ("draw-nan", ["draw", "--pose", "0", "0", "nan", "0", "0", "0", "--out", "{out}/robot.png"],
     2, ["--pose 0 0 nan 0 0 0", "finite"]),
    # sweeps
    ("sweep-mixed-scaled", ["sweep", "{bad}/mixed_scaled.toml", "--out", "{out}"], 2,
     ["values", "all numbers"]),
    ("sweep-mixed", ["sweep", "{bad}/mixed.toml", "--out", "{out}"], 2, ["values", "all numbers"]),
    ("sweep-missing", ["sweep", "{bad}/none.toml", "--out", "{out}"], 2, ["none.toml"]),
    # usage
    ("unknown-command", ["frobnicate"], 2, None),
    ("unknown-option", ["run", "track_circle", "--frobnicate"], 2, None),
]


def test_the_table_has_every_case():
    assert len(ROWS) >= 40 and len({row[0] for row in ROWS}) == len(ROWS)


@pytest.mark.parametrize("argv, status, words", [row[1:] for row in ROWS],
                         ids=[row[0] for row in ROWS])
def test_an_error_is_one_line_naming_the_culprit(argv, status, words, files, tmp_path, capsys):
    out = tmp_path / "out"
    argv = [str(a).replace("{bad}", str(files)).replace("{out}", str(out)) for a in argv]
    if argv[0] == "run" and "--out" not in argv:
        argv += ["--out", str(out)]
    code, stdout, stderr = run_row(argv, capsys)
    assert code == status, stderr
    assert "Traceback" not in stderr
    if words is not None:
        lines = stderr.strip().splitlines()
        assert len(lines) == (0 if status == 0 else 1) or argv[0] == "run" and \
            "refused before the first step" in stderr, stderr
        first = lines[0] if lines else ""
        for word in words:
            assert word.replace("{bad}", str(files)) in first, stderr
        if status == 2 and argv[0] in ("run", "draw", "workspace", "analyse", "sweep"):
            assert not out.exists(), "a refused run must not leave its output folder"


def test_a_run_that_fails_mid_run_exits_1_and_keeps_its_results(stubs, tmp_path, capsys):
    out = tmp_path / "failed"
    code, _, stderr = run_row(["run", "track_circle", "--no-progress", "--out", out,
                               "--set", "scenario.stop_time_s=0.05", "--swap",
                               f"plant={stubs['plant']}", "--set", "plant.fail_at_s=0.02"], capsys)
    assert code == 1 and "Traceback" not in stderr
    assert stderr.startswith("rss6 run: plant failed at step 20 (t = 0.02 s)")
    assert (out / "results.csv").is_file() and (out / "summary.json").is_file()


def test_debug_shows_the_traceback():
    run = subprocess.run([sys.executable, "-m", "rss6.cli", "run", "track_circle", "--debug",
                          "--set", "scenario.stop_time_s=abc"],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 1 and "Traceback" in run.stderr
    assert "ScenarioError: --set scenario.stop_time_s=abc" in run.stderr


def test_a_closed_pipe_is_not_an_error():
    # `rss6 scenarios | head -2`, with the reader gone before the first write (so the
    # write fails every time, not only when head wins the race)
    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        run = subprocess.run([sys.executable, "-m", "rss6.cli", "scenarios"], stdout=write_end,
                             stderr=subprocess.PIPE, text=True, timeout=120)
    finally:
        os.close(write_end)
    assert run.returncode == 0, run.stderr
    assert run.stderr == ""
