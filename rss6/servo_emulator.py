"""`rss6 servo-emulator`: six MX-64 servos behind a pseudo-terminal (or a given tty).

The emulator speaks Dynamixel Protocol 1.0 byte for byte (PING, READ, WRITE, SYNC_WRITE,
BULK_READ; REG_WRITE/ACTION too), keeps an MX-64 control table per servo and moves each
servo's present position towards its goal with a first-order response. It is written
independently of the C codec in ``fmus/bus`` so that the two check each other, and it is
itself checked against the official ``dynamixel-sdk`` client (tests/test_servo_emulator.py).

Pure Python: ``os.openpty`` and ``termios``; no pyserial.
"""
from __future__ import annotations

import argparse
import math
import os
import select
import signal
import termios
import threading
import time
import tty
from dataclasses import dataclass, field

HEADER = b"\xff\xff"
BROADCAST_ID = 0xFE
PING, READ, WRITE, REG_WRITE, ACTION, SYNC_WRITE, BULK_READ = 0x01, 0x02, 0x03, 0x04, 0x05, 0x83, 0x92
ERROR_RANGE, ERROR_CHECKSUM, ERROR_INSTRUCTION = 1 << 3, 1 << 4, 1 << 6

TABLE_BYTES = 74
MODEL_NUMBER_MX64 = 310
ADDRESS_ID, ADDRESS_RETURN_DELAY, ADDRESS_GOAL = 3, 5, 30
ADDRESS_POSITION, ADDRESS_SPEED, ADDRESS_LOAD, ADDRESS_CURRENT = 36, 38, 40, 68
ADDRESS_MOVING = 46
TICKS_PER_REV = 4096
SPEED_UNIT_RPM = 0.114
CURRENT_UNIT_A = 0.0045
CURRENT_PER_TICK_ERROR_A = 0.01   # emulated current per tick of position error (simple)
LOAD_PER_TICK_ERROR = 4           # emulated load units per tick of position error

BAUD_CONSTANTS = {rate: getattr(termios, f"B{rate}") for rate in
                  (9600, 19200, 38400, 57600, 115200, 230400, 460800, 500000, 576000, 921600,
                   1000000, 2000000, 3000000, 4000000) if hasattr(termios, f"B{rate}")}


class EmulatorError(RuntimeError):
    """The emulator cannot start (device missing, unsupported baud rate, bad IDs)."""


def checksum(body: bytes) -> int:
    """Protocol 1.0 checksum of ID, LEN, INST/ERR and parameters."""
    return (~sum(body)) & 0xFF


def status_packet(servo_id: int, error: int, params: bytes = b"") -> bytes:
    body = bytes([servo_id, len(params) + 2, error]) + params
    return HEADER + body + bytes([checksum(body)])


def _word(table: bytearray, address: int) -> int:
    return table[address] | (table[address + 1] << 8)


def _put_word(table: bytearray, address: int, value: int) -> None:
    table[address] = value & 0xFF
    table[address + 1] = (value >> 8) & 0xFF


def _direction_register(value: float, unit: float) -> int:
    """0..1023 for the positive sense, 1024..2047 (bit 10 set) for the negative one."""
    magnitude = min(1023, int(round(abs(value) / unit)))
    return magnitude | (0x400 if value < 0 and magnitude else 0)


@dataclass
class Mx64:
    """One emulated MX-64: its control table and a first-order position response.

    Parameters
    ----------
    servo_id : int
        Dynamixel ID (0..253).
    time_constant_s : float
        First-order time constant of the position response.
    alarm_bits : int
        Error bits this servo reports in every status packet (e.g. 1 << 5 overload), as a
        real servo does while the condition lasts.
    """

    servo_id: int
    time_constant_s: float = 0.05
    alarm_bits: int = 0
    table: bytearray = field(default_factory=lambda: bytearray(TABLE_BYTES))
    position_ticks: float = 2048.0
    registered: tuple[int, bytes] | None = None

    def __post_init__(self):
        _put_word(self.table, 0, MODEL_NUMBER_MX64)
        self.table[2] = 39                     # firmware version
        self.table[ADDRESS_ID] = self.servo_id
        self.table[4] = 1                      # baud rate register: 1 Mbps
        self.table[ADDRESS_RETURN_DELAY] = 0
        _put_word(self.table, 6, 0)            # CW angle limit
        _put_word(self.table, 8, 4095)         # CCW angle limit
        self.table[16] = 2                     # status return level: answer everything
        _put_word(self.table, 34, 1023)        # torque limit
        _put_word(self.table, ADDRESS_GOAL, int(self.position_ticks))
        self.advance(0.0)

    @property
    def id(self) -> int:
        return self.table[ADDRESS_ID]

    def advance(self, dt_s: float) -> None:
        """Move towards the goal for dt_s seconds; refresh the present registers."""
        goal = _word(self.table, ADDRESS_GOAL)
        previous = self.position_ticks
        if dt_s > 0.0:
            self.position_ticks += (goal - self.position_ticks) * (1.0 - math.exp(-dt_s / self.time_constant_s))
        speed_rpm = ((self.position_ticks - previous) / dt_s * 60.0 / TICKS_PER_REV) if dt_s > 0 else 0.0
        error_ticks = goal - self.position_ticks
        _put_word(self.table, ADDRESS_POSITION, int(round(self.position_ticks)) % TICKS_PER_REV)
        _put_word(self.table, ADDRESS_SPEED, _direction_register(speed_rpm, SPEED_UNIT_RPM))
        _put_word(self.table, ADDRESS_LOAD, _direction_register(LOAD_PER_TICK_ERROR * error_ticks, 1.0))
        current = 2048 + int(round(CURRENT_PER_TICK_ERROR_A * error_ticks / CURRENT_UNIT_A))
        _put_word(self.table, ADDRESS_CURRENT, max(0, min(4095, current)))
        self.table[ADDRESS_MOVING] = 1 if abs(error_ticks) >= 1.0 else 0

    def read(self, address: int, length: int) -> bytes:
        """Status packet for a READ of `length` bytes from `address`."""
        if length == 0 or address + length > TABLE_BYTES:
            return self.status(ERROR_RANGE)
        return self.status(0, bytes(self.table[address:address + length]))

    def status(self, error: int, params: bytes = b"") -> bytes:
        """A status packet from this servo, with its alarm bits added."""
        return status_packet(self.id, error | self.alarm_bits, params)

    def write(self, address: int, data: bytes) -> int:
        """Write registers; returns the status error bits."""
        if not data or address + len(data) > TABLE_BYTES:
            return ERROR_RANGE
        self.table[address:address + len(data)] = data
        return 0


class ServoEmulator:
    """Six (or any number of) MX-64 on one Protocol 1.0 bus: bytes in, bytes out.

    Parameters
    ----------
    ids : sequence of int
        Servo IDs, distinct, 0..253.
    time_constant_s : float
        First-order time constant of every servo's position response.
    clock : callable
        Seconds, monotonic; the servos advance by the time between instructions.
    """

    def __init__(self, ids=(1, 2, 3, 4, 5, 6), time_constant_s: float = 0.05,
                 clock=time.monotonic):
        ids = [int(i) for i in ids]
        if len(set(ids)) != len(ids) or any(not 0 <= i <= 253 for i in ids):
            raise EmulatorError(f"servo IDs must be distinct and in 0..253, got {ids}")
        self.servos = [Mx64(i, time_constant_s) for i in ids]
        self.clock = clock
        self.last_time_s = clock()
        self.buffer = bytearray()
        self.packets_handled = 0
        self.bad_checksums = 0

    def servo(self, servo_id: int) -> Mx64 | None:
        return next((s for s in self.servos if s.id == servo_id), None)

    def receive(self, data: bytes) -> bytes:
        """Consume bytes from the host; return the bytes the servos send back."""
        self.buffer += data
        now = self.clock()
        for servo in self.servos:
            servo.advance(now - self.last_time_s)
        self.last_time_s = now
        reply = bytearray()
        while True:
            packet = self._next_packet()
            if packet is None:
                return bytes(reply)
            reply += self._execute(*packet)
            self.packets_handled += 1

    def _next_packet(self):
        """(id, instruction, params) of the next valid packet, resynchronising on garbage."""
        while True:
            start = self.buffer.find(HEADER)
            if start < 0:
                del self.buffer[:-1 if self.buffer.endswith(b"\xff") else len(self.buffer)]
                return None
            del self.buffer[:start]
            if len(self.buffer) >= 3 and self.buffer[2] == 0xFF:
                del self.buffer[0]
                continue
            if len(self.buffer) < 4:
                return None
            length = self.buffer[3]
            if length < 2:
                del self.buffer[0]
                continue
            total = length + 4
            if len(self.buffer) < total:
                return None
            body = bytes(self.buffer[2:total - 1])
            if checksum(body) != self.buffer[total - 1]:
                self.bad_checksums += 1
                del self.buffer[0]
                continue
            del self.buffer[:total]
            return body[0], body[2], body[3:]

    def _execute(self, servo_id: int, instruction: int, params: bytes) -> bytes:
        servo = self.servo(servo_id)
        if instruction == SYNC_WRITE:
            if len(params) < 2 or params[1] == 0 or (len(params) - 2) % (params[1] + 1):
                return b""
            address, length = params[0], params[1]
            for k in range(2, len(params), length + 1):
                target = self.servo(params[k])
                if target is not None:
                    target.write(address, params[k + 1:k + 1 + length])
            return b""
        if instruction == BULK_READ:
            if len(params) < 4 or (len(params) - 1) % 3:
                return b""
            reply = bytearray()
            for k in range(1, len(params), 3):
                length, target_id, address = params[k], params[k + 1], params[k + 2]
                target = self.servo(target_id)
                if target is not None:
                    reply += target.read(address, length)
            return bytes(reply)
        if servo is None:
            return b""  # another ID, or a broadcast that needs no answer
        if instruction == PING:
            return servo.status(0)
        if instruction == READ and len(params) == 2:
            return servo.read(params[0], params[1])
        if instruction == WRITE and len(params) >= 2:
            return servo.status(servo.write(params[0], params[1:]))
        if instruction == REG_WRITE and len(params) >= 2:
            servo.registered = (params[0], bytes(params[1:]))
            return servo.status(0)
        if instruction == ACTION:
            if servo.registered is not None:
                servo.write(*servo.registered)
                servo.registered = None
            return b""
        return servo.status(ERROR_INSTRUCTION)


class EmulatorPort:
    """A pseudo-terminal (or a given tty) with a ServoEmulator serving it.

    ``path`` is what a client opens. ``serve_forever`` (or ``start`` for a background
    thread) answers instructions until ``stop``.
    """

    def __init__(self, emulator: ServoEmulator, device: str | None = None, baud: int = 1000000):
        self.emulator = emulator
        self._stop = threading.Event()
        self._thread = None
        if device is None:
            self.fd, self._slave_fd = os.openpty()
            tty.setraw(self._slave_fd)  # the client may reconfigure it; raw is the default
            self.path = os.ttyname(self._slave_fd)
        else:
            if baud not in BAUD_CONSTANTS:
                raise EmulatorError(f"--baud {baud} is not a termios rate: {sorted(BAUD_CONSTANTS)}")
            try:
                self.fd = os.open(device, os.O_RDWR | os.O_NOCTTY)
            except OSError as error:
                raise EmulatorError(f"cannot open --device {device}: {error.strerror}") from None
            tty.setraw(self.fd)
            attributes = termios.tcgetattr(self.fd)
            attributes[4] = attributes[5] = BAUD_CONSTANTS[baud]
            termios.tcsetattr(self.fd, termios.TCSANOW, attributes)
            self._slave_fd = None
            self.path = device

    def serve_forever(self, poll_s: float = 0.02) -> None:
        while not self._stop.is_set():
            ready, _, _ = select.select([self.fd], [], [], poll_s)
            if not ready:
                continue
            try:
                data = os.read(self.fd, 4096)
            except OSError:
                time.sleep(poll_s)  # no client on the other side right now
                continue
            reply = self.emulator.receive(data)
            if reply:
                os.write(self.fd, reply)

    def request_stop(self) -> None:
        """Make serve_forever return (safe from signal handlers and other threads)."""
        self._stop.set()

    def start(self) -> "EmulatorPort":
        self._thread = threading.Thread(target=self.serve_forever, name="servo-emulator",
                                        daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        for fd in (self.fd, self._slave_fd):
            if fd is not None:
                os.close(fd)
        self.fd = self._slave_fd = None

    def __enter__(self) -> "EmulatorPort":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--device", help="serve this tty instead of a new pseudo-terminal")
    parser.add_argument("--baud", type=int, default=1000000, help="baud rate for --device")
    parser.add_argument("--ids", type=int, nargs="+", default=[1, 2, 3, 4, 5, 6],
                        help="servo IDs (default 1..6)")
    parser.add_argument("--time-constant", type=float, default=0.05, metavar="S",
                        help="first-order position time constant in s (default 0.05)")
    parser.add_argument("--link", help="also make this symlink to the pseudo-terminal")
    parser.add_argument("--duration", type=float, metavar="S",
                        help="stop after S seconds (default: until SIGINT/SIGTERM)")


def run(args: argparse.Namespace) -> int:
    try:
        port = EmulatorPort(ServoEmulator(args.ids, args.time_constant), args.device, args.baud)
    except EmulatorError as error:
        print(f"servo-emulator: {error}")
        return 2
    if args.link:
        if os.path.islink(args.link):
            os.unlink(args.link)
        os.symlink(port.path, args.link)
    print(port.path, flush=True)
    signal.signal(signal.SIGTERM, lambda *_: port.request_stop())
    if args.duration is not None:
        timer = threading.Timer(args.duration, port.request_stop)
        timer.daemon = True
        timer.start()
    try:
        port.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        port.stop()
        if args.link and os.path.islink(args.link):
            os.unlink(args.link)
    return 0
