"""`rss6 servo-emulator`: six MX-64 servos behind a pseudo-terminal (or a given tty).

The firmware (control tables, Protocol 1.0 framing, error bits) is ``models.mx64_firmware``,
shared with ``rss6 virtual-robot``; this module adds a first-order position response per
servo, moved by the wall clock between instructions. It is written independently of the C
codec in ``fmus/bus`` so that the two check each other, and it is checked against the
official ``dynamixel-sdk`` client (tests/test_servo_emulator.py).
"""
from __future__ import annotations

import argparse
import math
import time

from models.mx64_firmware import Mx64, ServoBus, baud_register
from rss6.servo_port import PortError, ServoPort, serve_until_signal

TICKS_PER_REV = 4096
SPEED_UNIT_RPM = 0.114
CURRENT_UNIT_A = 0.0045
CURRENT_PER_TICK_ERROR_A = 0.01   # emulated current per tick of position error (simple)
LOAD_PER_TICK_ERROR = 4           # emulated load units per tick of position error


class EmulatorError(RuntimeError):
    """The emulator cannot start (bad IDs, a time constant that is not positive)."""

    exit_status = 2     # the command line's status for bad input (rss6.cli)


def _direction_register(value: float, unit: float) -> int:
    """0..1023 for the positive sense, 1024..2047 (bit 10 set) for the negative one."""
    magnitude = min(1023, int(round(abs(value) / unit)))
    return magnitude | (0x400 if value < 0 and magnitude else 0)


class FirstOrderServo(Mx64):
    """An MX-64 whose present position follows its goal with a first-order response.

    Parameters
    ----------
    servo_id : int
        Dynamixel ID (0..253).
    time_constant_s : float
        First-order time constant of the position response (> 0).
    temperature_C : int, overload : bool
        Conditions the servo reports (overheating above its limit, overload) while they last.
    """

    def __init__(self, servo_id: int, time_constant_s: float = 0.05,
                 baud_register_value: int = 252, return_delay_register: int = 0):
        if not time_constant_s > 0.0:
            raise EmulatorError(f"time constant must be positive, got {time_constant_s} s")
        super().__init__(servo_id, baud_register_value, return_delay_register)
        self.time_constant_s = time_constant_s
        self.position_ticks = float(self.goal_ticks())
        self.temperature_C = 25
        self.overload_condition = False
        self.advance(0.0)

    def advance(self, dt_s: float) -> None:
        """Move towards the goal (while the torque is on) for dt_s seconds; refresh the
        present registers."""
        goal = self.goal_ticks()
        previous = self.position_ticks
        if dt_s > 0.0 and self.torque_enabled:
            self.position_ticks += (goal - self.position_ticks) * (1.0 - math.exp(-dt_s / self.time_constant_s))
        speed_rpm = ((self.position_ticks - previous) / dt_s * 60.0 / TICKS_PER_REV) if dt_s > 0 else 0.0
        error_ticks = (goal - self.position_ticks) if self.torque_enabled else 0.0
        self.set_present(int(round(self.position_ticks)) % TICKS_PER_REV,
                         _direction_register(speed_rpm, SPEED_UNIT_RPM),
                         _direction_register(LOAD_PER_TICK_ERROR * error_ticks, 1.0),
                         2048 + int(round(CURRENT_PER_TICK_ERROR_A * error_ticks / CURRENT_UNIT_A)),
                         temperature=self.temperature_C, overload=self.overload_condition)


class ServoEmulator:
    """First-order MX-64 servos on one Protocol 1.0 bus: a servo end for :class:`ServoPort`.

    Parameters
    ----------
    ids : sequence of int
        Servo IDs, distinct, 0..253.
    time_constant_s : float
        First-order time constant of every servo's position response (> 0).
    baud_bps : float
        The servos' baud-rate register (a pty ignores it).
    """

    def __init__(self, ids=(1, 2, 3, 4, 5, 6), time_constant_s: float = 0.05,
                 baud_bps: float = 3e6):
        ids = [int(i) for i in ids]
        try:
            self.bus = ServoBus([FirstOrderServo(i, time_constant_s, baud_register(baud_bps))
                                 for i in ids])
        except ValueError as error:
            raise EmulatorError(str(error)) from None
        self.last_time_s = None

    @property
    def servos(self) -> list[FirstOrderServo]:
        return self.bus.servos

    def servo(self, servo_id: int) -> FirstOrderServo | None:
        return self.bus.servo(servo_id)

    def _advance_to(self, now_s: float) -> None:
        dt_s = 0.0 if self.last_time_s is None else now_s - self.last_time_s
        for servo in self.servos:
            servo.advance(dt_s)
        self.last_time_s = now_s

    def receive(self, data: bytes, now_s: float) -> list[tuple[float, bytes]]:
        """Bytes from the host at `now_s`: the (delay, status bytes) to send back."""
        self._advance_to(now_s)
        replies = []
        for _, packet_replies in self.bus.receive(data, now_s):
            replies += [(reply.return_delay_s, reply.data) for reply in packet_replies]
        return replies

    def idle(self, now_s: float) -> None:
        return None


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--device", help="serve this tty instead of a new pseudo-terminal")
    parser.add_argument("--baud", type=int, default=1000000, help="baud rate for --device")
    parser.add_argument("--ids", type=int, nargs="+", default=[1, 2, 3, 4, 5, 6],
                        help="servo IDs (default 1..6)")
    parser.add_argument("--time-constant", type=float, default=0.05, metavar="S",
                        help="first-order position time constant in s (default 0.05)")
    parser.add_argument("--link", help="also make this symlink to the pseudo-terminal "
                        "(refused if the path exists)")
    parser.add_argument("--duration", type=float, metavar="S",
                        help="stop after S seconds (default: until SIGINT/SIGTERM)")


def run(args: argparse.Namespace) -> int:
    try:
        emulator = ServoEmulator(args.ids, args.time_constant)
        port = ServoPort(emulator, args.device, args.baud, link=args.link, clock=time.monotonic)
    except (EmulatorError, PortError) as error:
        print(f"servo-emulator: {error}")
        return 2
    serve_until_signal(port, args.duration)
    return 0
