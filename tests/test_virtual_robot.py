"""`rss6 virtual-robot`: the plant FMU behind a pty, answered by the MX-64 firmware.

The official dynamixel-sdk drives it (ping, read, write, sync write, bulk read, reg write +
action, status return level); lock-step answers are a function of the bytes alone; the
command refuses bad values in one line and removes its link on SIGTERM."""
import json
import subprocess
import sys
import time

import dynamixel_sdk.port_handler
import numpy as np
import pytest
from dynamixel_sdk import COMM_RX_TIMEOUT, COMM_SUCCESS, GroupBulkRead, GroupSyncWrite, PacketHandler, PortHandler

from cosim.virtual_robot import PlantServos, VirtualRobot, make_servos, plant_setup
from models.mx64_firmware import BROADCAST_ID, BULK_READ, SYNC_WRITE, instruction_packet
from models.params import load_robot
from cosim.master.paths import REPO_ROOT
from rss6.servo_port import ServoPort

PLANT = REPO_ROOT / "fmus" / "build" / "Rss6Plant.fmu"
BUS_FMU = REPO_ROOT / "fmus" / "build" / "DynamixelBus.fmu"
ROBOT = load_robot()
IDS = list(ROBOT["servo.ids"])
PERIOD_S = ROBOT["bus.control_period_s"]


def _robot(lockstep=True, plant=True):
    bus = make_servos(IDS, ROBOT["bus.baud_rate_bps"], ROBOT["bus.return_delay_s"])
    servos = PlantServos(PLANT, plant_setup(None)) if plant else None
    return VirtualRobot(bus, servos, lockstep, PERIOD_S), servos


@pytest.fixture
def sdk(monkeypatch, tmp_path):
    """(port handler, packet handler, report) with `rss6 virtual-robot --lockstep` (default
    plant) in its own process; ``report()`` stops it and returns its report."""
    monkeypatch.setattr(dynamixel_sdk.port_handler, "LATENCY_TIMER", 50)
    link, record = tmp_path / "robot", tmp_path / "record.npy"
    process = subprocess.Popen([sys.executable, "-m", "rss6.cli", "virtual-robot", "--link",
                                str(link), "--lockstep", "--record", str(record)],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def report():
        process.terminate()
        assert process.wait(timeout=60) == 0, process.stderr.read()
        return json.loads(record.with_suffix(".json").read_text())

    try:
        assert process.stdout.readline().startswith("/dev/pts/")
        port = PortHandler(str(link))
        assert port.openPort()
        try:
            assert port.setBaudRate(3000000)
            yield port, PacketHandler(1.0), report
        finally:
            port.closePort()
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()


def _cycle(port, packets, goals):
    """One host cycle as the bus makes it: SYNC_WRITE of goals, BULK_READ of 36..41."""
    group = GroupSyncWrite(port, packets, 30, 2)
    for servo_id, goal in zip(IDS, goals):
        assert group.addParam(servo_id, [goal & 0xFF, goal >> 8])
    assert group.txPacket() == COMM_SUCCESS
    read = GroupBulkRead(port, packets)
    for servo_id in IDS:
        assert read.addParam(servo_id, 36, 6)
    read.makeParam()
    # dynamixel-sdk 4.1.0: GroupBulkRead.txRxPacket() raises TypeError with Protocol 1.0
    assert packets.bulkReadTx(port, read.param, 3 * len(IDS)) == COMM_SUCCESS
    assert read.rxPacket() == COMM_SUCCESS
    return [read.getData(i, 36, 2) for i in IDS]


def _home_ticks():
    robot, plant = _robot()
    try:
        return [s.value("present_position") for s in robot.bus.servos]
    finally:
        plant.end()


def test_sdk_ping_read_write_against_the_plant(sdk):
    port, packets, _ = sdk
    home = _home_ticks()                                  # the plant's registers at t = 0
    for servo_id, ticks in zip(IDS, home):
        assert packets.ping(port, servo_id) == (310, COMM_SUCCESS, 0)
        assert packets.read2ByteTxRx(port, servo_id, 36) == (ticks, COMM_SUCCESS, 0)
    assert packets.write2ByteTxRx(port, IDS[0], 30, home[0] + 40) == (COMM_SUCCESS, 0)
    assert packets.read2ByteTxRx(port, IDS[0], 30)[0] == home[0] + 40
    assert packets.write2ByteTxRx(port, IDS[0], 36, 0) == (COMM_SUCCESS, 1 << 3)   # read-only


def test_sdk_sync_write_and_bulk_read_move_the_plant_in_lock_step(sdk):
    port, packets, report = sdk
    home = _home_ticks()
    goals = [h + 30 for h in home]
    for _ in range(150):                                   # 0.3 s of plant time
        positions = _cycle(port, packets, goals)
    figures = report()
    assert figures["plant_time_s"] == pytest.approx(150 * PERIOD_S)
    assert figures["host_cycles"] == 150 and figures["mode"] == "lockstep"
    # Each servo went most of the way to its goal (plant physics, not a first-order toy).
    for position, start, goal in zip(positions, home, goals):
        assert abs(goal - position) < 0.5 * abs(goal - start), (positions, goals)


def test_sdk_reg_write_action_and_status_return_level(sdk):
    port, packets, _ = sdk
    start = packets.read2ByteTxRx(port, IDS[1], 30)[0]
    assert packets.regWriteTxRx(port, IDS[1], 30, 2, [(start + 9) & 0xFF, (start + 9) >> 8]) == (COMM_SUCCESS, 0)
    assert packets.read2ByteTxRx(port, IDS[1], 30)[0] == start
    assert packets.action(port, BROADCAST_ID) == COMM_SUCCESS
    assert packets.read2ByteTxRx(port, IDS[1], 30)[0] == start + 9
    assert packets.write1ByteTxRx(port, IDS[2], 16, 1)[0] == COMM_RX_TIMEOUT   # level 1: reads only
    assert packets.read1ByteTxRx(port, IDS[2], 16)[:2] == (1, COMM_SUCCESS)


def _sync_write(address, values):
    return instruction_packet(BROADCAST_ID, SYNC_WRITE, bytes([address, 2]) + b"".join(
        bytes([i, v & 0xFF, v >> 8]) for i, v in zip(IDS, values)))


BULK_READ_36 = instruction_packet(BROADCAST_ID, BULK_READ, bytes([0]) + b"".join(
    bytes([6, i, 36]) for i in IDS))


def _cycle_bytes(goals):
    return _sync_write(30, goals) + BULK_READ_36


def test_lock_step_answers_depend_on_the_bytes_alone():
    """The same bytes at different wall times (and chunkings) give the same answers."""
    answers = []
    for chunk, clock in ((1000, lambda k: 0.001 * k), (7, lambda k: 5.0 + 0.002 * k)):
        robot, plant = _robot()
        try:
            home = [robot.bus.servo(i).value("present_position") for i in IDS]
            replies, k = [], 0
            for cycle in range(40):
                data = _cycle_bytes([h + 25 * (cycle > 5) for h in home])
                for start in range(0, len(data), chunk):
                    replies += [r for _, r in robot.receive(data[start:start + chunk], clock(k))]
                    k += 1
            answers.append(b"".join(replies))
            assert robot.plant.time_s == pytest.approx(40 * PERIOD_S)
        finally:
            plant.end()
    assert answers[0] == answers[1]
    assert len(answers[0]) == 40 * 6 * 12


def test_torque_off_holds_the_last_goal():
    robot, plant = _robot()
    try:
        servo = robot.bus.servos[0]
        home = servo.value("present_position")
        robot.receive(_cycle_bytes([s.value("present_position") for s in robot.bus.servos]), 0.0)
        assert servo.write(30, (home + 300).to_bytes(2, "little")) == 0
        assert servo.write(24, b"\x00") == 0                # torque off before the goal acts
        # Host cycles that write the moving speed, not the goals: 0.1 s of plant time.
        for _ in range(50):
            robot.receive(_sync_write(32, [0] * 6) + BULK_READ_36, 0.0)
        assert abs(servo.value("present_position") - home) <= 2
        assert servo.goal_ticks() == home + 300
    finally:
        plant.end()


def _command(*arguments, **kwargs):
    return subprocess.run([sys.executable, "-m", "rss6.cli", "virtual-robot", *arguments],
                          capture_output=True, text=True, timeout=120, **kwargs)


def test_bad_values_are_refused_in_one_line(tmp_path):
    taken = tmp_path / "taken"
    taken.write_text("keep me")
    result = _command("--link", str(taken))
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [
        f"virtual-robot: --link {taken}: a file is already there (remove it or choose another path)"]
    assert taken.read_text() == "keep me"
    result = _command("--link", str(tmp_path / "dxl"), "--plant", str(BUS_FMU))
    assert result.returncode == 2 and len(result.stderr.strip().splitlines()) == 1
    assert "is not a plant:" in result.stderr and "missing input ext_force[1]" in result.stderr
    result = _command("--link", str(tmp_path / "dxl"), "--realtime", "--lockstep")
    assert result.returncode == 2 and "not allowed with" in result.stderr
    assert not (tmp_path / "dxl").exists()


def test_command_serves_the_sdk_and_removes_its_link_on_sigterm(tmp_path, monkeypatch):
    monkeypatch.setattr(dynamixel_sdk.port_handler, "LATENCY_TIMER", 50)
    link = tmp_path / "robot"
    process = subprocess.Popen([sys.executable, "-m", "rss6.cli", "virtual-robot", "--link",
                                str(link), "--realtime"], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    try:
        path = process.stdout.readline().strip()
        assert path.startswith("/dev/pts/") and str(link.resolve()) == path
        port = PortHandler(str(link))
        assert port.openPort()
        packets = PacketHandler(1.0)
        start = packets.read2ByteTxRx(port, IDS[0], 36)[0]
        assert packets.write2ByteTxRx(port, IDS[0], 30, start + 50) == (COMM_SUCCESS, 0)
        time.sleep(1.0)                                     # real time: the plant moves meanwhile
        position, result, _ = packets.read2ByteTxRx(port, IDS[0], 36)
        port.closePort()
        assert result == COMM_SUCCESS and abs(position - (start + 50)) < 10
    finally:
        process.terminate()
        assert process.wait(timeout=60) == 0
    assert not link.exists() and not link.is_symlink()
    report = process.stderr.read()
    assert "mode realtime" in report and "max_lateness_s" in report


def test_a_plant_that_reports_voltage_temperature_or_overload_sets_the_alarm_bits():
    """Optional plant outputs (beyond the contract) become the firmware's lasting bits."""
    from cosim.virtual_robot import _load_present
    from models.mx64_firmware import ERROR_OVERHEATING, ERROR_OVERLOAD, ERROR_VOLTAGE, Mx64

    servo = Mx64(1)
    servo.write(18, b"\x00")                                 # no shutdown: keep reporting
    registers = {"dxl_present_position": 2048, "dxl_present_speed": 0, "dxl_present_load": 0,
                 "dxl_current": 2048}
    _load_present(servo, registers)
    assert servo.alarms() == 0
    _load_present(servo, {**registers, "dxl_present_voltage": 45, "dxl_overload": 1})
    assert servo.alarms() == ERROR_VOLTAGE | ERROR_OVERLOAD
    _load_present(servo, {**registers, "dxl_present_voltage": 120, "dxl_present_temperature": 85})
    assert servo.alarms() == ERROR_OVERHEATING
