"""MX-64T firmware, Dynamixel Protocol 1.0: control tables and the byte stream, no I/O.

What a bus of MX-64T servos does with the bytes a host sends: a byte-stream parser with an
inter-byte timeout (:class:`PacketParser`), one control table per servo with the firmware's
access rules and ranges (:class:`Mx64`), and the bus that dispatches packets to servos and
returns their status packets with each servo's return delay (:class:`ServoBus`).
Time is an argument (``now_s``), never read from a clock; motion is someone else's job:
whoever moves the servos (``rss6 servo-emulator``'s first-order model, ``rss6
virtual-robot``'s plant FMU) writes the present registers with :meth:`Mx64.set_present` and
reads the goal with :meth:`Mx64.goal_ticks` while :attr:`Mx64.torque_enabled`.

Facts: /work/shared/reference/dynamixel-mx64.md and the ROBOTIS e-manual (Protocol 1.0, MX-64
control table). Where they are silent the choice is written in docs/bus.md ("Firmware
assumptions") and marked "assumption" here.
"""
from __future__ import annotations

from dataclasses import dataclass

HEADER = b"\xff\xff"
BROADCAST_ID = 0xFE
MAX_ID = 253
PING, READ, WRITE, REG_WRITE, ACTION, FACTORY_RESET = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
SYNC_WRITE, BULK_READ = 0x83, 0x92

# Status error bits (reference: bit 0 input voltage ... bit 6 instruction).
ERROR_VOLTAGE = 1 << 0
ERROR_ANGLE_LIMIT = 1 << 1
ERROR_OVERHEATING = 1 << 2
ERROR_RANGE = 1 << 3
ERROR_CHECKSUM = 1 << 4
ERROR_OVERLOAD = 1 << 5
ERROR_INSTRUCTION = 1 << 6
ALARM_BITS = ERROR_VOLTAGE | ERROR_OVERHEATING | ERROR_OVERLOAD   # conditions, not replies

MODEL_NUMBER_MX64 = 310
FIRMWARE_VERSION = 39
TABLE_BYTES = 74                 # addresses 0..73
INTER_BYTE_TIMEOUT_S = 0.01      # assumption: a pause this long inside a packet drops it
RETURN_DELAY_UNIT_S = 2e-6
TICKS_MAX = 4095


@dataclass(frozen=True)
class Register:
    """One control-table entry: address, size in bytes, writable, value range, default."""

    name: str
    address: int
    size: int
    writable: bool
    low: int = 0
    high: int = 0
    default: int = 0


# The MX-64 (Protocol 1.0) control table. Defaults are the factory ones; `factory_table`
# and the servo-end programs overwrite ID, baud rate and return delay with the robot's.
REGISTERS = (
    Register("model_number", 0, 2, False, default=MODEL_NUMBER_MX64),
    Register("firmware_version", 2, 1, False, default=FIRMWARE_VERSION),
    Register("id", 3, 1, True, 0, MAX_ID, 1),
    Register("baud_rate", 4, 1, True, 0, 254, 34),
    Register("return_delay_time", 5, 1, True, 0, 254, 250),
    Register("cw_angle_limit", 6, 2, True, 0, TICKS_MAX, 0),
    Register("ccw_angle_limit", 8, 2, True, 0, TICKS_MAX, TICKS_MAX),
    Register("temperature_limit", 11, 1, True, 0, 99, 80),      # range: assumption
    Register("min_voltage_limit", 12, 1, True, 50, 160, 60),
    Register("max_voltage_limit", 13, 1, True, 50, 160, 160),
    Register("max_torque", 14, 2, True, 0, 1023, 1023),
    Register("status_return_level", 16, 1, True, 0, 2, 2),
    Register("alarm_led", 17, 1, True, 0, 127, 36),
    Register("shutdown", 18, 1, True, 0, 127, 36),
    Register("multi_turn_offset", 20, 2, True, 0, 0xFFFF, 0),   # signed on the servo
    Register("resolution_divider", 22, 1, True, 1, 4, 1),
    Register("torque_enable", 24, 1, True, 0, 1, 0),
    Register("led", 25, 1, True, 0, 1, 0),
    Register("d_gain", 26, 1, True, 0, 254, 0),
    Register("i_gain", 27, 1, True, 0, 254, 0),
    Register("p_gain", 28, 1, True, 0, 254, 32),
    Register("goal_position", 30, 2, True, 0, TICKS_MAX, 2048),
    Register("moving_speed", 32, 2, True, 0, 2047, 0),
    Register("torque_limit", 34, 2, True, 0, 1023, 1023),
    Register("present_position", 36, 2, False, default=2048),
    Register("present_speed", 38, 2, False),
    Register("present_load", 40, 2, False),
    Register("present_voltage", 42, 1, False, default=120),
    Register("present_temperature", 43, 1, False, default=25),
    Register("registered", 44, 1, False),
    Register("moving", 46, 1, False),
    Register("lock", 47, 1, True, 0, 1, 0),
    Register("punch", 48, 2, True, 0, 1023, 0),
    Register("realtime_tick", 50, 2, False),
    Register("current", 68, 2, True, 0, TICKS_MAX, 2048),
    Register("torque_control_mode_enable", 70, 1, True, 0, 1, 0),
    Register("goal_torque", 71, 2, True, 0, 2047, 0),
    Register("goal_acceleration", 73, 1, True, 0, 254, 0),
)
ADDRESS = {register.name: register.address for register in REGISTERS}
_SPAN = {register.name: (register.address, register.size) for register in REGISTERS}
_MIN_VOLTAGE, _MAX_VOLTAGE, _PRESENT_VOLTAGE = (ADDRESS[n] for n in (
    "min_voltage_limit", "max_voltage_limit", "present_voltage"))
_TEMPERATURE_LIMIT, _PRESENT_TEMPERATURE = ADDRESS["temperature_limit"], ADDRESS["present_temperature"]
ADDRESS_ID = ADDRESS["id"]
_OWNER = {}                      # every byte address -> the register holding it
for _register in REGISTERS:
    for _offset in range(_register.size):
        _OWNER[_register.address + _offset] = _register


def checksum(body: bytes) -> int:
    """Protocol 1.0 checksum of ID, LEN, INST/ERR and parameters."""
    return (~sum(body)) & 0xFF


def instruction_packet(servo_id: int, instruction: int, params: bytes = b"") -> bytes:
    """``FF FF ID LEN INST P.. CHK``."""
    body = bytes([servo_id, len(params) + 2, instruction]) + bytes(params)
    return HEADER + body + bytes([checksum(body)])


def status_packet(servo_id: int, error: int, params: bytes = b"") -> bytes:
    """``FF FF ID LEN ERR P.. CHK``."""
    return instruction_packet(servo_id, error, params)


def baud_rate_bps(register: int) -> float:
    """Bit rate of the baud-rate register: 2 Mbps / (value + 1); 250/251/252 = 2.25/2.5/3 M."""
    return {250: 2.25e6, 251: 2.5e6, 252: 3e6}.get(register, 2e6 / (register + 1))


def baud_register(bps: float) -> int:
    """The register value for a bit rate (inverse of :func:`baud_rate_bps`)."""
    special = {2.25e6: 250, 2.5e6: 251, 3e6: 252}
    if bps in special:
        return special[bps]
    value = round(2e6 / bps - 1)
    if not 0 <= value <= 249 or abs(baud_rate_bps(value) - bps) > 0.03 * bps:
        raise ValueError(f"{bps:g} bit/s has no MX-64 baud-rate register value")
    return value


def factory_table() -> bytearray:
    """A control table with every register at its factory default."""
    table = bytearray(TABLE_BYTES)
    for register in REGISTERS:
        table[register.address:register.address + register.size] = \
            register.default.to_bytes(register.size, "little")
    return table


class Mx64:
    """One MX-64's firmware: control table, registered write, alarm conditions.

    Parameters
    ----------
    servo_id : int
        ID register (0..253).
    baud_register_value, return_delay_register : int
        Registers 4 and 5 as configured for the robot (factory: 34 and 250).
    """

    def __init__(self, servo_id: int, baud_register_value: int = 34,
                 return_delay_register: int = 250):
        self.table = factory_table()
        self.table[ADDRESS["id"]] = servo_id
        self.table[ADDRESS["baud_rate"]] = baud_register_value
        self.table[ADDRESS["return_delay_time"]] = return_delay_register
        self.registered: tuple[int, bytes] | None = None
        self.overload = False    # set by the plant; voltage and temperature are registers

    # -------------------------------------------------------------- registers

    @property
    def id(self) -> int:
        return self.table[ADDRESS_ID]

    def value(self, name: str) -> int:
        """The register `name` as an unsigned integer."""
        address, size = _SPAN[name]
        table = self.table
        return table[address] if size == 1 else table[address] | table[address + 1] << 8

    def _put(self, name: str, value: int) -> None:
        address, size = _SPAN[name]
        self.table[address] = value & 0xFF
        if size == 2:
            self.table[address + 1] = (value >> 8) & 0xFF

    @property
    def torque_enabled(self) -> bool:
        return self.table[ADDRESS["torque_enable"]] == 1

    def goal_ticks(self) -> int:
        return self.value("goal_position")

    @property
    def return_delay_s(self) -> float:
        return RETURN_DELAY_UNIT_S * self.table[ADDRESS["return_delay_time"]]

    def set_present(self, position: int, speed: int, load: int, current: int,
                    voltage: int | None = None, temperature: int | None = None,
                    overload: bool = False) -> None:
        """Present registers from whoever moves the servo (register units, as on the wire).

        `voltage` (0.1 V) and `temperature` (°C) are kept at their last value when None;
        `overload` is the plant's word that the load cannot be held. A condition whose bit
        is set in the shutdown register turns the torque off, as the firmware does.
        """
        self._put("present_position", min(max(int(position), 0), TICKS_MAX))
        self._put("present_speed", int(speed) & 0x7FF)
        self._put("present_load", int(load) & 0x7FF)
        self._put("current", min(max(int(current), 0), TICKS_MAX))
        if voltage is not None:
            self._put("present_voltage", min(max(int(voltage), 0), 255))
        if temperature is not None:
            self._put("present_temperature", min(max(int(temperature), 0), 255))
        self.overload = bool(overload)
        moving = abs(self.goal_ticks() - self.value("present_position")) > 1 \
            or self.value("present_speed") & 0x3FF
        self._put("moving", 1 if moving else 0)
        if self.alarms() & self.table[ADDRESS["shutdown"]]:
            self._put("torque_enable", 0)

    def alarms(self) -> int:
        """Error bits of the conditions that last (voltage, overheating, overload)."""
        bits = 0
        table = self.table
        if not table[_MIN_VOLTAGE] <= table[_PRESENT_VOLTAGE] <= table[_MAX_VOLTAGE]:
            bits |= ERROR_VOLTAGE
        if table[_PRESENT_TEMPERATURE] > table[_TEMPERATURE_LIMIT]:
            bits |= ERROR_OVERHEATING
        if self.overload:
            bits |= ERROR_OVERLOAD
        return bits

    # -------------------------------------------------------------- instructions

    def check_write(self, address: int, data: bytes) -> int:
        """Error bits a WRITE of `data` at `address` would get (0: it is accepted).

        Range error: empty data, past the table, a reserved or read-only byte, or a register
        value outside its range (a 2-byte register written in part is checked with its other
        byte as it stands). Angle-limit error: a goal position outside the angle limits.
        """
        if not data or address + len(data) > TABLE_BYTES:
            return ERROR_RANGE
        owners = [_OWNER.get(a) for a in range(address, address + len(data))]
        if any(owner is None or not owner.writable for owner in owners):
            return ERROR_RANGE
        staged = bytearray(self.table)
        staged[address:address + len(data)] = data
        for register in dict.fromkeys(owners):
            value = int.from_bytes(staged[register.address:register.address + register.size],
                                   "little")
            if not register.low <= value <= register.high:
                return ERROR_RANGE
        goal = _OWNER[ADDRESS["goal_position"]]
        if goal in owners:
            value = int.from_bytes(staged[goal.address:goal.address + 2], "little")
            low, high = (int.from_bytes(staged[a:a + 2], "little") for a in (6, 8))
            if (low or high) and not low <= value <= high:    # both 0: wheel mode, no limit
                return ERROR_ANGLE_LIMIT
        return 0

    def write(self, address: int, data: bytes) -> int:
        """WRITE: error bits (nothing is written on an error).

        Writing the goal position turns the torque on (assumption, as AX/MX servos do
        under Protocol 1.0).
        """
        error = self.check_write(address, data)
        if error:
            return error
        self.table[address:address + len(data)] = data
        if address <= ADDRESS["goal_position"] + 1 and address + len(data) > ADDRESS["goal_position"]:
            self._put("torque_enable", 1)
        return 0

    def read(self, address: int, length: int) -> tuple[int, bytes]:
        """READ: (error bits, data); a range error for an empty or too long read."""
        if length == 0 or address + length > TABLE_BYTES:
            return ERROR_RANGE, b""
        return 0, bytes(self.table[address:address + length])

    def reg_write(self, address: int, data: bytes) -> int:
        """REG_WRITE: checked now, carried out at ACTION."""
        error = self.check_write(address, data)
        if not error:
            self.registered = (address, bytes(data))
            self._put("registered", 1)
        return error

    def action(self) -> int:
        """ACTION: carry out the registered write; instruction error if there is none."""
        if self.registered is None:
            return ERROR_INSTRUCTION
        address, data = self.registered
        self.registered = None
        self._put("registered", 0)
        return self.write(address, data)

    def factory_reset(self) -> None:
        """FACTORY_RESET: every register back to its factory default (ID 1, 57600 bps)."""
        self.table[:] = factory_table()
        self.registered = None

    def answers(self, instruction: int) -> bool:
        """Whether the status return level lets this servo answer `instruction`.

        0: PING only, 1: PING and reads, 2: everything (e-manual).
        """
        level = self.table[ADDRESS["status_return_level"]]
        return instruction == PING or level == 2 or (level == 1 and instruction in (READ, BULK_READ))

    def status(self, error: int, params: bytes = b"") -> bytes:
        """A status packet from this servo, with the lasting alarm bits added."""
        return status_packet(self.id, error | self.alarms(), params)


# ------------------------------------------------------------------ the byte stream

@dataclass(frozen=True)
class Packet:
    """An instruction packet as received; ``checksum_ok`` False: its checksum was wrong."""

    servo_id: int
    instruction: int
    params: bytes
    checksum_ok: bool = True
    wire_bytes: int = 0


class PacketParser:
    """Protocol 1.0 instruction packets from a byte stream, the way the firmware frames them.

    ``FF FF`` then ID (a further ``FF`` still counts as header), LEN (< 2: not a packet,
    hunt for the next header), then LEN bytes. A complete packet is returned whether its
    checksum is right or not, and its bytes are consumed either way: a packet hidden inside
    a corrupted one is not replayed later. A pause of more than `inter_byte_timeout_s`
    between two bytes of one packet drops the partial packet.
    """

    def __init__(self, inter_byte_timeout_s: float = INTER_BYTE_TIMEOUT_S):
        self.inter_byte_timeout_s = inter_byte_timeout_s
        self.partial = bytearray()
        self.last_byte_s = None
        self.dropped_bytes = 0

    def feed(self, data: bytes, now_s: float) -> list[Packet]:
        """Packets completed by `data`, all of whose bytes arrived at `now_s`."""
        if (self.partial and self.last_byte_s is not None
                and now_s - self.last_byte_s > self.inter_byte_timeout_s):
            self.dropped_bytes += len(self.partial)
            self.partial.clear()
        if data:
            self.last_byte_s = now_s
        packets = []
        for byte in data:
            packet = self._push(byte)
            if packet is not None:
                packets.append(packet)
        return packets

    def _push(self, byte: int) -> Packet | None:
        partial = self.partial
        partial.append(byte)
        n = len(partial)
        if n <= 2:
            if byte != 0xFF:
                self.dropped_bytes += n
                partial.clear()
            return None
        if n == 3:
            if byte == 0xFF:               # FF FF FF: still the header
                del partial[0]
                self.dropped_bytes += 1
            return None
        if n == 4:
            if byte < 2:                   # LEN too short: not a packet
                self.dropped_bytes += n
                partial.clear()
            return None
        if n < partial[3] + 4:
            return None
        body = bytes(partial[2:-1])
        packet = Packet(body[0], body[2], body[3:], checksum(body) == partial[-1], n)
        partial.clear()
        return packet


@dataclass(frozen=True)
class Reply:
    """Status bytes one servo sends, after its return delay."""

    data: bytes
    return_delay_s: float


class ServoBus:
    """MX-64 servos on one Protocol 1.0 bus: bytes in, status packets out, no I/O.

    Parameters
    ----------
    servos : sequence of Mx64
        The servos on the bus (IDs distinct).
    inter_byte_timeout_s : float
        See :class:`PacketParser`.
    """

    def __init__(self, servos, inter_byte_timeout_s: float = INTER_BYTE_TIMEOUT_S):
        self.servos = list(servos)
        ids = [s.id for s in self.servos]
        if len(set(ids)) != len(ids) or any(not 0 <= i <= MAX_ID for i in ids):
            raise ValueError(f"servo IDs must be distinct and in 0..{MAX_ID}, got {ids}")
        self.parser = PacketParser(inter_byte_timeout_s)
        self.packets_handled = 0
        self.bad_checksums = 0
        self.sync_writes = 0

    def servo(self, servo_id: int) -> Mx64 | None:
        for servo in self.servos:
            if servo.table[ADDRESS_ID] == servo_id:
                return servo
        return None

    def receive(self, data: bytes, now_s: float) -> list[tuple[Packet, list[Reply]]]:
        """Carry out the packets `data` completes; each with the replies it causes, in order."""
        handled = []
        for packet in self.parser.feed(data, now_s):
            self.packets_handled += 1
            handled.append((packet, self.execute(packet)))
        return handled

    def execute(self, packet: Packet) -> list[Reply]:
        """One instruction packet: apply it and return the status packets it causes."""
        if not packet.checksum_ok:
            self.bad_checksums += 1
            servo = self.servo(packet.servo_id)
            if servo is None or not servo.answers(packet.instruction):
                return []
            return [Reply(servo.status(ERROR_CHECKSUM), servo.return_delay_s)]
        if packet.servo_id == BROADCAST_ID:
            return self._broadcast(packet)
        servo = self.servo(packet.servo_id)
        if servo is None:
            return []
        error, data = self._unicast(servo, packet.instruction, packet.params)
        if not servo.answers(packet.instruction):
            return []
        return [Reply(servo.status(error, data), servo.return_delay_s)]

    def _unicast(self, servo: Mx64, instruction: int, params: bytes) -> tuple[int, bytes]:
        """(error bits, status parameters); a malformed parameter list is an instruction
        error (assumption)."""
        if instruction == PING and not params:
            return 0, b""
        if instruction == READ and len(params) == 2:
            return servo.read(params[0], params[1])
        if instruction == WRITE and len(params) >= 2:
            return servo.write(params[0], params[1:]), b""
        if instruction == REG_WRITE and len(params) >= 2:
            return servo.reg_write(params[0], params[1:]), b""
        if instruction == ACTION and not params:
            return servo.action(), b""
        if instruction == FACTORY_RESET and not params:
            servo.factory_reset()
            return 0, b""
        return ERROR_INSTRUCTION, b""

    def _broadcast(self, packet: Packet) -> list[Reply]:
        instruction, params = packet.instruction, packet.params
        if instruction == SYNC_WRITE:
            self._sync_write(params)
        elif instruction == BULK_READ:
            return self._bulk_read(params)
        elif instruction in (WRITE, REG_WRITE, ACTION) and (instruction == ACTION) == (not params):
            for servo in self.servos:
                self._unicast(servo, instruction, params)
        return []                     # anything else broadcast: ignored, no reply

    def _sync_write(self, params: bytes) -> None:
        """SYNC_WRITE: each servo takes its slice if its own write checks pass."""
        if len(params) < 2 or params[1] == 0 or (len(params) - 2) % (params[1] + 1):
            return
        address, length = params[0], params[1]
        self.sync_writes += 1
        for k in range(2, len(params), length + 1):
            servo = self.servo(params[k])
            if servo is not None:
                servo.write(address, params[k + 1:k + 1 + length])

    def _bulk_read(self, params: bytes) -> list[Reply]:
        """BULK_READ (``00`` then length, ID, address per servo): status packets in order."""
        if len(params) < 4 or (len(params) - 1) % 3:
            return []
        replies = []
        for k in range(1, len(params), 3):
            length, servo_id, address = params[k], params[k + 1], params[k + 2]
            servo = self.servo(servo_id)
            if servo is not None and servo.answers(BULK_READ):
                error, data = servo.read(address, length)
                replies.append(Reply(servo.status(error, data), servo.return_delay_s))
        return replies
