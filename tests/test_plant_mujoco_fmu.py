"""Rss6PlantMuJoCo.fmu: valid FMI 2.0, the plant contract, outside hosts, the same servo and
physics as the Exudyn plant, bad input refused with a message (docs/plant.md, MuJoCo plant)."""
import ctypes
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from cosim.master.contracts import check_contract
from cosim.master.slave import FmuSlave
from models import mx64
from models.params import load_robot
from models.plant import Rss6PlantSim
from cosim.master.paths import FMU_BUILD_DIR
from test_plant_fmu import _MESSAGE_SINK, _process_callbacks

FMU_PATH = FMU_BUILD_DIR / "Rss6PlantMuJoCo.fmu"
SERVO_LIB = Path(__file__).resolve().parents[1] / "build" / "lib" / "libmx64_servo.so"
TOOLS = Path("../shared/tools")


class Instance:
    """An FMU2Slave of the MuJoCo plant whose logger keeps the messages."""

    def __init__(self, tmp_path, strings=None, reals=None, integers=None, initialise=True):
        self.description = read_model_description(FMU_PATH)
        self.refs = {v.name: v.valueReference for v in self.description.modelVariables}
        self.messages = []
        _MESSAGE_SINK[:] = [self.messages]
        self.fmu = FMU2Slave(guid=self.description.guid,
                             unzipDirectory=extract(FMU_PATH, unzipdir=tmp_path / "unzip"),
                             modelIdentifier="Rss6PlantMuJoCo", instanceName="plant")
        self.fmu.instantiate(callbacks=_process_callbacks(), loggingOn=True)
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        for name, value in (strings or {}).items():
            self.fmu.setString([self.refs[name]], [value])
        for name, value in (reals or {}).items():
            self.fmu.setReal([self.refs[name]], [value])
        for name, value in (integers or {}).items():
            self.fmu.setInteger([self.refs[name]], [value])
        if initialise:
            self.fmu.exitInitializationMode()

    def real(self, base, size):
        names = [base] if size == 1 else [f"{base}[{k}]" for k in range(1, size + 1)]
        return np.array(self.fmu.getReal([self.refs[n] for n in names]))

    def integer(self, base, size=6):
        return np.array(self.fmu.getInteger([self.refs[f"{base}[{k}]"] for k in range(1, size + 1)]))

    def errors(self):
        return [text for status, text in self.messages if status >= 3]

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def test_fmu_validates_and_meets_the_plant_contract():
    assert validate_fmu(str(FMU_PATH)) == []
    assert check_contract("plant", FmuSlave("plant", FMU_PATH).variables()) == []
    description = read_model_description(FMU_PATH)
    for variable in description.modelVariables:
        assert variable.description, variable.name
        if variable.type == "Real":
            assert variable.unit, variable.name


def test_the_fmu_carries_mujoco_and_its_model(tmp_path):
    folder = Path(extract(FMU_PATH, unzipdir=tmp_path / "unzip"))
    binary = folder / "binaries" / "linux64" / "Rss6PlantMuJoCo.so"
    assert (binary.parent / "libmujoco.so.4.0.0").is_file()
    assert (folder / "resources" / "rss6_robot.xml").is_file()
    dynamic = subprocess.run(["readelf", "-d", str(binary)], capture_output=True, text=True).stdout
    assert "libmujoco.so.4.0.0" in dynamic and "$ORIGIN" in dynamic


class _ServoLib:
    """models/mx64_servo.c through ctypes, laid out as mx64_servo.h."""

    def __init__(self, robot):
        self.lib = ctypes.CDLL(str(SERVO_LIB))
        motor, servo = mx64.MotorConstants.from_robot(robot), mx64.ServoConstants.from_robot(robot)
        fields = [motor.gear_ratio, motor.supply_voltage_V, motor.resistance_ohm,
                  motor.torque_constant_Nm_per_A, motor.gear_efficiency, motor.rotor_inertia_kgm2,
                  motor.current_limit_A, motor.coulomb_friction_Nm, motor.viscous_friction_Nms,
                  *servo.zero_offset_ticks, *servo.direction, servo.ticks_per_rev,
                  servo.pid_rate_hz, servo.pwm_full_scale,
                  robot["servo.p_gain_register"], robot["servo.i_gain_register"],
                  robot["servo.d_gain_register"], robot["servo.speed_unit_rpm"],
                  servo.load_unit_fraction, servo.current_unit_A, 0.02]
        self.params = (ctypes.c_double * len(fields))(*map(float, fields))
        # mx64_bank: constants (params + 12 derived) + 4 x 6 state + pid_count
        self.bank = (ctypes.c_double * (len(fields) + 12 + 24 + 1))()
        self.lib.mx64_constants_init(self.bank, self.params)
        self.bank_python = mx64.ServoBank(motor, servo, 0.02)

    def state(self, offset):
        start = len(self.params) + 12 + 6 * offset
        return list(self.bank[start:start + 6])


def test_the_c_servo_model_is_servobank_value_for_value(robot):
    servo = _ServoLib(robot)
    python = servo.bank_python
    rng = np.random.default_rng(5)
    ints, doubles = ctypes.c_int * 6, ctypes.c_double * 6
    integral, error = [0.0] * 6, [0.0] * 6
    for _ in range(200):
        goal = rng.integers(1800, 2300, 6).tolist()
        present = rng.integers(1800, 2300, 6).tolist()
        servo.lib.mx64_pid_sample(servo.bank, ints(*goal), ints(*present))
        pwm, integral, error = python.pid(goal, present, integral, error)
        assert servo.state(2) == pwm and servo.state(0) == integral and servo.state(1) == error
        voltage = python.voltage(pwm)
        assert servo.state(3) == voltage
        qdot = (rng.normal(0.0, 0.05, 6) * rng.choice([1.0, 30.0], 6)).tolist()
        offset, damping = doubles(), doubles()
        servo.lib.mx64_linear_drive(servo.bank, doubles(*qdot), offset, damping)
        assert (list(offset), list(damping)) == tuple(map(list, python.linear_drive(voltage, qdot)))
        current = doubles()
        servo.lib.mx64_current(servo.bank, doubles(*qdot), current)
        assert list(current) == python.current(voltage, qdot)
        speed, load, register = ints(), ints(), ints()
        sensed = [i + n for i, n in zip(current, rng.normal(0.0, 0.01, 6))]
        servo.lib.mx64_status_registers(servo.bank, doubles(*qdot), current, doubles(*sensed),
                                        speed, load, register)
        assert (list(speed), list(load), list(register)) == tuple(
            python.status_registers(qdot, list(current), sensed))
    servo.lib.mx64_position_register.restype = ctypes.c_int
    for q in rng.uniform(-1.5, 1.5, 50):
        for leg in range(6):
            assert servo.lib.mx64_position_register(servo.bank, leg, ctypes.c_double(q)) == \
                mx64.position_register(np.full(6, q), python.servo)[leg]


def test_holding_at_home_like_the_exudyn_plant(tmp_path, robot):
    instance = Instance(tmp_path)
    exudyn = Rss6PlantSim(robot)
    exudyn.setup(robot.home_pose)
    assert instance.real("constraint_error", 1)[0] < 1e-12
    assert (instance.integer("dxl_present_position") == exudyn.get("dxl_present_position")).all()
    closure = 0.0
    for k in range(300):
        instance.fmu.doStep(k * 1e-3, 1e-3)
        exudyn.do_step(k * 1e-3, 1e-3)
        closure = max(closure, instance.real("constraint_error", 1)[0])
    pose = instance.real("pose", 6)
    instance.close()
    assert closure < 1e-6                                            # the loops stay closed
    # the same sag (0.24 mm) within a tenth of what one encoder tick moves the platform
    assert np.abs(pose - exudyn.get("pose")).max() < 1.5e-5


@pytest.mark.parametrize("body, point", [(1, [0.03, -0.02, 0.0]), (4, [0.07, 0.0, 0.0]),
                                         (11, [0.15, 0.01, 0.0])])
def test_a_wrench_projects_on_the_platform_as_in_the_exudyn_plant(tmp_path, robot, body, point):
    """true_wrench from MuJoCo's Jacobians against models.plant.projected_wrench (through G_u)
    one step after a load on the platform, a crank and a rod."""
    instance = Instance(tmp_path)
    exudyn = Rss6PlantSim(robot)
    exudyn.setup(robot.home_pose)
    inputs = {"ext_point": point, "ext_force": [1.0, -2.0, 3.0], "ext_torque": [0.05, 0.02, -0.04]}
    exudyn.set("ext_body", body)
    instance.fmu.setInteger([instance.refs["ext_body"]], [body])
    for name, value in inputs.items():
        exudyn.set(name, value)
        instance.fmu.setReal([instance.refs[f"{name}[{k}]"] for k in (1, 2, 3)], value)
    instance.fmu.doStep(0.0, 1e-3)
    exudyn.do_step(0.0, 1e-3)
    expected, got = exudyn.get("true_wrench"), instance.real("true_wrench", 6)
    instance.close()
    assert np.abs(expected).max() > 0.1
    np.testing.assert_allclose(got, expected, atol=1e-4 * np.abs(expected).max())


@pytest.mark.parametrize("name, value, fragment", [
    ("ext_force[2]", math.nan, "ext_force[2]: must be finite"),
    ("ext_point[1]", math.inf, "ext_point[1]: must be finite"),
    ("dxl_goal_position[3]", 5000, "dxl_goal_position[3]: goal position register must be in 0..4095"),
    ("ext_body", 14, "ext_body: body index must be"),
])
def test_bad_input_is_logged_and_discarded(tmp_path, name, value, fragment):
    instance = Instance(tmp_path)
    instance.fmu.doStep(0.0, 1e-3)
    setter = instance.fmu.setReal if isinstance(value, float) else instance.fmu.setInteger
    setter([instance.refs[name]], [value])
    with pytest.raises(FMICallException, match="discard"):
        instance.fmu.doStep(1e-3, 1e-3)
    assert any(fragment in text for text in instance.errors()), instance.messages
    instance.fmu.freeInstance()


@pytest.mark.parametrize("kwargs, fragment", [
    ({"reals": {"start_pose[3]": 0.6}}, "unreachable pose"),
    ({"reals": {"start_pose[3]": 0.12}}, "unreachable pose"),
    ({"strings": {"robot_file": "/elsewhere/robot.toml"}}, "robot_file: the MuJoCo plant is generated"),
    ({"strings": {"robot_overrides": "geometry.rod_length=0.3"}}, "geometry.rod_length: is built into"),
    ({"strings": {"robot_overrides": "inertia.platform.mass=-1"}}, "inertia.platform.mass: -1 is outside"),
    ({"strings": {"robot_overrides": '{"no.such.key": 1}'}}, "no.such.key: no such parameter"),
    ({"strings": {"robot_overrides": "{not json"}}, "robot_overrides: not valid JSON"),
    ({"strings": {"robot_overrides": "motor.coulomb_friction=[1, 2]"}}, "expected 1 value(s), got 2"),
    ({"integers": {"obstacle_kind": 3}}, "obstacle_kind: must be 0, 1 or 2"),
])
def test_bad_parameters_are_an_error_at_initialisation(tmp_path, kwargs, fragment):
    instance = Instance(tmp_path, initialise=False, **kwargs)
    with pytest.raises(FMICallException, match="(?i)error"):
        instance.fmu.exitInitializationMode()
    assert any(fragment in text for text in instance.errors()), instance.messages
    instance.fmu.freeInstance()


def test_overrides_reach_the_true_robot(tmp_path):
    text = '{"inertia.platform.mass": 0.7, "motor.coulomb_friction": 0.0}'
    heavy = Instance(tmp_path / "heavy", strings={"robot_overrides": text})
    default = Instance(tmp_path / "default")
    robot = load_robot(overrides={"inertia.platform.mass": 0.7, "motor.coulomb_friction": 0.0})
    exudyn = Rss6PlantSim(robot)
    exudyn.setup(robot.home_pose)
    for k in range(100):
        for plant in (heavy.fmu, default.fmu):
            plant.doStep(k * 1e-3, 1e-3)
        exudyn.do_step(k * 1e-3, 1e-3)
    z_heavy, z_default = heavy.real("pose[3]", 1)[0], default.real("pose[3]", 1)[0]
    heavy.close()
    default.close()
    assert z_heavy == pytest.approx(exudyn.get("pose[3]"), abs=1.5e-5)
    assert z_default - z_heavy > 1e-4               # the heavier platform sags more


def test_a_plane_pushes_back_along_its_normal(tmp_path):
    """A plane 0.5 mm below the platform's probes, free side down (the platform inside): the
    contact force points down, acts at the platform's centre and is in the true wrench (read
    in the first steps: within 15 ms the force pushes the platform out of the plane)."""
    instance = Instance(tmp_path, integers={"obstacle_kind": 1},
                        reals={"obstacle_point[3]": 0.2495, "obstacle_normal[3]": -1.0})
    for k in range(3):
        instance.fmu.doStep(k * 1e-3, 1e-3)
    force, point = instance.real("contact_force", 3), instance.real("contact_point", 3)
    wrench = instance.real("true_wrench", 6)
    instance.close()
    assert force[2] < -1.0 and abs(force[0]) + abs(force[1]) < 1e-6 * abs(force[2])
    assert np.abs(point[:2]).max() < 1e-6 and point[2] == pytest.approx(0.2495, abs=1e-3)
    np.testing.assert_allclose(wrench[:3], force, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("tool, arguments", [
    ("fmusim", ["simulate", "--output-interval", "0.001", "--stop-time", "0.2"]),
    ("fmuCheck.linux64", ["-h", "0.001", "-s", "0.2"]),
])
def test_outside_hosts_run_it(tmp_path, tool, arguments):
    binary = TOOLS / tool
    if not binary.exists():
        pytest.skip(f"{binary} not found (docs: /work/shared/tools/README.md)")
    output = tmp_path / "out.csv"
    flag = ["--output-file", str(output)] if tool == "fmusim" else ["-o", str(output)]
    done = subprocess.run([str(binary), *arguments, *flag, str(FMU_PATH)], capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    lines = output.read_text().splitlines()
    assert len(lines) > 150 and "pose[3]" in lines[0]


def test_the_hosts_mujoco_error_handlers_are_left_as_they_were(tmp_path):
    """MuJoCo's error and warning handlers are process-wide (shared with, e.g., its Python
    bindings in the same host): the FMU's are in place only inside its calls."""
    folder = Path(extract(FMU_PATH, unzipdir=tmp_path / "unzip"))
    library = ctypes.CDLL(str(folder / "binaries" / "linux64" / "libmujoco.so.4.0.0"))

    def handlers():
        return [ctypes.c_void_p.in_dll(library, name).value
                for name in ("mju_user_error", "mju_user_warning")]

    before = handlers()
    instance = Instance(tmp_path / "instance")
    for k in range(3):
        instance.fmu.doStep(k * 1e-3, 1e-3)
        instance.real("true_wrench", 6)            # the lazily computed outputs call MuJoCo too
    instance.close()
    assert handlers() == before
