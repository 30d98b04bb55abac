"""DynamixelBus.fmu in serial mode, end to end over a pseudo-terminal to `rss6 servo-emulator`."""
import math
import time

import pytest
from fmpy.fmi1 import FMICallException

from cosim.master.bus_fmu import BusDriver
from models.params import load_robot
from rss6.servo_emulator import FirstOrderServo, ServoEmulator
from rss6.servo_port import ServoPort

ROBOT = load_robot()
DIRECTION = ROBOT["servo.direction"]
ZERO = ROBOT["servo.zero_offset_ticks"]
PERIOD_S = ROBOT["bus.control_period_s"]


def _serial(port, **extra):
    # A generous timeout: it costs nothing while servos answer, and the Python emulator
    # thread may be starved for milliseconds on a loaded machine.
    return {"serial_mode": True, "serial_device": port.path, "baud_rate": 1_000_000,
            "serial_timeout": 0.2, **extra}


def _goal_register(servo):
    return servo.table[30] | servo.table[31] << 8


def _step_until(bus, condition, max_steps=500):
    """Step until condition(bus) holds: serial readings arrive after wall-clock bus time."""
    for _ in range(max_steps):
        bus.step(PERIOD_S)
        if condition(bus):
            return True
    return False


@pytest.mark.parametrize("read_mode", ["bulk", "read"])
def test_end_to_end_over_a_pty(read_mode):
    emulator = ServoEmulator(time_constant_s=0.01)
    for k, servo in enumerate(emulator.servos):
        servo.position_ticks = 1500.0 + 100 * k
        servo.write(30, bytes([(1500 + 100 * k) & 0xFF, (1500 + 100 * k) >> 8]))
        servo.advance(0.0)
    with ServoPort(emulator) as port, BusDriver(_serial(port, read_mode=read_mode)) as bus:
        # Start-up read: the emulator's positions, and the goals hold them.
        for k in range(6):
            expected = DIRECTION[k] * (1500 + 100 * k - ZERO[k]) * 2 * math.pi / 4096
            assert bus.get(f"position[{k + 1}]") == pytest.approx(expected, abs=1e-12)
        assert bus.get_array("dxl_goal_position") == [1500 + 100 * k for k in range(6)]
        goals = [0.2 * (k - 2.5) for k in range(6)]
        bus.set_array("goal_position", goals)
        for _ in range(5):
            bus.step(PERIOD_S)
        # The SYNC_WRITE went over the wire into the emulated control tables.
        for k, servo in enumerate(emulator.servos):
            ticks = round(ZERO[k] + DIRECTION[k] * goals[k] * 4096 / (2 * math.pi))
            assert _goal_register(servo) == ticks == bus.get(f"dxl_goal_position[{k + 1}]")
        # Let the servos settle (first order, 10 ms: 15 time constants) and read them back.
        # A reading is delivered one measured (wall-clock) cycle time after its cycle
        # starts, so on a loaded machine it may take a few steps to show.
        time.sleep(0.15)
        settled = lambda: all(abs(bus.get(f"position[{k + 1}]") - goals[k]) <= 2 * math.pi / 4096
                              for k in range(6))
        for _ in range(50):
            bus.step(PERIOD_S)
            if settled():
                break
        assert settled(), (bus.get_array("position"), bus.get("cycle_time"), bus.get("error_count"))
        assert bus.get("bus_ok")
        assert bus.get("error_count") == 0
        assert 0.0 < bus.get("cycle_time") < 0.5
        # A servo's alarm (overload, bit 5) arrives in its status packets' error byte.
        assert bus.get_array("servo_error") == [0] * 6
        emulator.servo(2).overload_condition = True
        emulator.servo(2).write(18, b"\x00")    # no shutdown: keep the torque on
        assert _step_until(bus, lambda b: b.get("servo_error[2]") == 32)
        assert bus.get_array("servo_error") == [0, 32, 0, 0, 0, 0]
        assert bus.get("error_count") == 0       # an alarm is not a communication error


def test_missing_servo_is_counted_drops_bus_ok_and_recovers():
    emulator = ServoEmulator([1, 2, 3, 4, 5], time_constant_s=0.01)   # servo 6 absent
    timeout_s = 0.2
    with ServoPort(emulator) as port, \
            BusDriver(_serial(port, failure_limit=2, serial_timeout=timeout_s)) as bus:
        assert bus.get("error_count") == 2            # start-up read: both groups of servo 6
        assert bus.get("bus_ok")                      # one failure < limit
        bus.set_array("goal_position", [0.1] * 6)
        # Each cycle waits serial_timeout twice (once per register group) for servo 6, so
        # it is longer than the period: delivered late and reported as an overrun.
        assert _step_until(bus, lambda b: b.get("overrun_count") >= 1)
        assert not bus.get("bus_ok")
        assert bus.get("overrun")
        assert bus.get("cycle_time") >= 2 * timeout_s
        assert bus.get("error_count") == 2 + 2 * bus.get("overrun_count")
        # The other servos still answer and get their goals.
        assert _goal_register(emulator.servo(1)) == round(ZERO[0] + DIRECTION[0] * 0.1 * 4096 / (2 * math.pi))
        # Servo 6 comes back: one good cycle resets its failure count and bus_ok recovers.
        emulator.servos.append(FirstOrderServo(6, time_constant_s=0.01))
        assert _step_until(bus, lambda b: b.get("bus_ok"))


def test_bad_device_and_baud_rate_are_named():
    log = []
    with pytest.raises(FMICallException):
        BusDriver({"serial_mode": True, "serial_device": "/dev/does-not-exist"}, log=log)
    assert any("serial_device" in message and "does-not-exist" in message for _, message in log)
    emulator = ServoEmulator()
    with ServoPort(emulator) as port:
        log = []
        with pytest.raises(FMICallException):
            BusDriver(_serial(port, baud_rate=250_000), log=log)
        assert any("baud_rate 250000" in message for _, message in log)


def test_vanished_device_is_an_error_count_not_a_crash():
    emulator = ServoEmulator()
    port = ServoPort(emulator).start()
    with BusDriver(_serial(port)) as bus:
        bus.step(PERIOD_S)
        port.stop()                                  # the other end goes away
        assert _step_until(bus, lambda b: not b.get("bus_ok"))
        # Every cycle after that fails all twelve replies (send and receive fail at once).
        assert bus.get("error_count") >= 3 * 12
        assert bus.get("error_count") % 12 == 0
