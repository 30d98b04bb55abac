"""models.mx64_firmware byte for byte: every status error bit, the access rules, REG_WRITE and
ACTION, broadcasts, status return level, framing with an inter-byte timeout."""
import pytest

from models.mx64_firmware import (ACTION, BROADCAST_ID, BULK_READ, ERROR_ANGLE_LIMIT,
                                  ERROR_CHECKSUM, ERROR_INSTRUCTION, ERROR_OVERHEATING,
                                  ERROR_OVERLOAD, ERROR_RANGE, ERROR_VOLTAGE, INTER_BYTE_TIMEOUT_S,
                                  PING, READ, REG_WRITE, SYNC_WRITE, WRITE, Mx64, ServoBus,
                                  baud_rate_bps, baud_register, instruction_packet, status_packet)

IDS = [1, 2, 3, 4, 5, 6]


def _bus():
    return ServoBus([Mx64(i, baud_register_value=252, return_delay_register=0) for i in IDS])


def _send(bus, data, now_s=0.0):
    """All status bytes the servos send for `data`, concatenated."""
    return b"".join(reply.data for _, replies in bus.receive(data, now_s) for reply in replies)


def _word(value):
    return bytes([value & 0xFF, value >> 8])


def _error(reply):
    assert reply[:2] == b"\xff\xff" and len(reply) == reply[3] + 4
    return reply[4]


def test_ping_read_write_round_trip():
    bus = _bus()
    assert _send(bus, instruction_packet(3, PING)) == status_packet(3, 0)
    assert _send(bus, instruction_packet(3, READ, bytes([0, 2]))) == status_packet(3, 0, _word(310))
    assert _send(bus, instruction_packet(3, WRITE, bytes([30]) + _word(3000))) == status_packet(3, 0)
    assert bus.servo(3).goal_ticks() == 3000
    assert bus.servo(3).torque_enabled               # a goal turns the torque on
    assert _send(bus, instruction_packet(42, PING)) == b""     # nobody there


def test_checksum_error_is_answered_with_bit_4_and_nothing_is_done():
    bus = _bus()
    packet = bytearray(instruction_packet(2, WRITE, bytes([30]) + _word(100)))
    packet[-1] ^= 0x01
    assert _send(bus, bytes(packet)) == status_packet(2, ERROR_CHECKSUM)
    assert bus.servo(2).goal_ticks() == 2048
    assert bus.bad_checksums == 1


def test_instruction_error_for_unknown_instructions_malformed_params_and_bare_action():
    bus = _bus()
    assert _error(_send(bus, instruction_packet(1, 0x55))) == ERROR_INSTRUCTION
    assert _error(_send(bus, instruction_packet(1, READ, bytes([36])))) == ERROR_INSTRUCTION
    assert _error(_send(bus, instruction_packet(1, ACTION))) == ERROR_INSTRUCTION   # nothing registered


def test_range_error_past_the_table_on_read_only_or_reserved_bytes_and_out_of_range_values():
    bus = _bus()
    servo = bus.servo(1)
    before = bytes(servo.table)
    cases = [
        instruction_packet(1, READ, bytes([70, 10])),                 # past address 73
        instruction_packet(1, READ, bytes([36, 0])),                  # empty read
        instruction_packet(1, WRITE, bytes([0]) + _word(1)),          # model number: read-only
        instruction_packet(1, WRITE, bytes([36]) + _word(5)),         # present position: read-only
        instruction_packet(1, WRITE, bytes([10, 0])),                 # reserved address 10
        instruction_packet(1, WRITE, bytes([30]) + _word(4096)),      # goal beyond 4095
        instruction_packet(1, WRITE, bytes([16, 3])),                 # status return level 0..2
        instruction_packet(1, WRITE, bytes([24, 2])),                 # torque enable 0..1
        instruction_packet(1, WRITE, bytes([34]) + _word(1024)),      # torque limit 0..1023
        instruction_packet(1, WRITE, bytes([3, 254])),                # ID 254 is broadcast
    ]
    for packet in cases:
        assert _error(_send(bus, packet)) == ERROR_RANGE, packet.hex(" ")
    assert bytes(servo.table) == before                              # nothing written


def test_angle_limit_error_keeps_the_old_goal():
    bus = _bus()
    assert _error(_send(bus, instruction_packet(4, WRITE, bytes([6]) + _word(1000) + _word(3000)))) == 0
    assert _error(_send(bus, instruction_packet(4, WRITE, bytes([30]) + _word(3500)))) == ERROR_ANGLE_LIMIT
    assert bus.servo(4).goal_ticks() == 2048
    assert _error(_send(bus, instruction_packet(4, WRITE, bytes([30]) + _word(2500)))) == 0


def test_lasting_conditions_set_voltage_overheating_and_overload_in_every_status():
    bus = _bus()
    servo = bus.servo(5)
    servo.set_present(2048, 0, 0, 2048, voltage=170)                 # 17 V > max 16 V
    assert _error(_send(bus, instruction_packet(5, PING))) == ERROR_VOLTAGE
    servo.set_present(2048, 0, 0, 2048, voltage=120, temperature=81)
    assert _error(_send(bus, instruction_packet(5, PING))) == ERROR_OVERHEATING
    servo.set_present(2048, 0, 0, 2048, temperature=30, overload=True)
    assert _error(_send(bus, instruction_packet(5, READ, bytes([36, 2])))) == ERROR_OVERLOAD
    servo.set_present(2048, 0, 0, 2048)
    assert _error(_send(bus, instruction_packet(5, PING))) == 0


def test_overload_in_the_shutdown_mask_turns_the_torque_off():
    bus = _bus()
    servo = bus.servo(6)
    _send(bus, instruction_packet(6, WRITE, bytes([30]) + _word(2100)))
    assert servo.torque_enabled
    servo.set_present(2048, 0, 0, 2048, overload=True)                # shutdown default 36
    assert not servo.torque_enabled
    _send(bus, instruction_packet(6, WRITE, bytes([18, 0])))          # no shutdown bits
    _send(bus, instruction_packet(6, WRITE, bytes([24, 1])))
    servo.set_present(2048, 0, 0, 2048, overload=True)
    assert servo.torque_enabled


def test_reg_write_waits_for_action_and_broadcast_action_gets_no_reply():
    bus = _bus()
    for servo_id in (1, 2):
        reply = _send(bus, instruction_packet(servo_id, REG_WRITE, bytes([30]) + _word(1000 + servo_id)))
        assert reply == status_packet(servo_id, 0)
    assert [bus.servo(i).goal_ticks() for i in (1, 2)] == [2048, 2048]
    assert _send(bus, instruction_packet(1, READ, bytes([44, 1]))) == status_packet(1, 0, b"\x01")
    assert _send(bus, instruction_packet(BROADCAST_ID, ACTION)) == b""
    assert [bus.servo(i).goal_ticks() for i in (1, 2)] == [1001, 1002]
    assert bus.servo(1).value("registered") == 0
    # A REG_WRITE out of range is refused at once and not registered.
    assert _error(_send(bus, instruction_packet(3, REG_WRITE, bytes([30]) + _word(5000)))) == ERROR_RANGE
    assert _error(_send(bus, instruction_packet(3, ACTION))) == ERROR_INSTRUCTION


def test_broadcast_write_and_sync_write_apply_without_reply():
    bus = _bus()
    assert _send(bus, instruction_packet(BROADCAST_ID, WRITE, bytes([30]) + _word(1500))) == b""
    assert [s.goal_ticks() for s in bus.servos] == [1500] * 6
    params = bytes([30, 2]) + b"".join(bytes([i]) + _word(2000 + i) for i in IDS)
    assert _send(bus, instruction_packet(BROADCAST_ID, SYNC_WRITE, params)) == b""
    assert [s.goal_ticks() for s in bus.servos] == [2000 + i for i in IDS]
    # A servo whose slice is out of range ignores it; the others take theirs.
    params = bytes([30, 2]) + bytes([1]) + _word(4096) + bytes([2]) + _word(100)
    _send(bus, instruction_packet(BROADCAST_ID, SYNC_WRITE, params))
    assert [bus.servo(1).goal_ticks(), bus.servo(2).goal_ticks()] == [2001, 100]
    assert _send(bus, instruction_packet(BROADCAST_ID, PING)) == b""


def test_bulk_read_answers_in_order():
    bus = _bus()
    params = bytes([0]) + b"".join(bytes([2, i, 36]) for i in (3, 1, 2))
    assert _send(bus, instruction_packet(BROADCAST_ID, BULK_READ, params)) == \
        b"".join(status_packet(i, 0, _word(2048)) for i in (3, 1, 2))


def test_status_return_level_0_1_2():
    bus = _bus()
    write = instruction_packet(1, WRITE, bytes([30]) + _word(1234))
    read = instruction_packet(1, READ, bytes([30, 2]))
    # The level in force after the instruction decides (assumption, docs/bus.md).
    assert _send(bus, instruction_packet(1, WRITE, bytes([16, 1]))) == b""
    assert _send(bus, write) == b""                                   # level 1: reads only
    assert _send(bus, read) == status_packet(1, 0, _word(1234))
    assert _send(bus, instruction_packet(1, PING)) == status_packet(1, 0)
    assert _send(bus, instruction_packet(1, WRITE, bytes([16, 0]))) == b""
    assert _send(bus, read) == b""                                    # level 0: PING only
    assert _send(bus, instruction_packet(1, PING)) == status_packet(1, 0)
    bulk = instruction_packet(BROADCAST_ID, BULK_READ, bytes([0, 2, 1, 36, 2, 2, 36]))
    assert _send(bus, bulk) == status_packet(2, 0, _word(2048))
    assert _send(bus, instruction_packet(1, WRITE, bytes([16, 2]))) == status_packet(1, 0)
    assert _send(bus, write) == status_packet(1, 0)


def test_return_delay_time_comes_with_each_reply():
    bus = _bus()
    _send(bus, instruction_packet(2, WRITE, bytes([5, 250])))
    (_, replies), = bus.receive(instruction_packet(2, PING), 0.0)
    assert replies[0].return_delay_s == pytest.approx(500e-6)


def test_a_fragment_then_a_pause_then_valid_packets():
    """No deafness, no stale replay, no buffered write carried out."""
    bus = _bus()
    write = instruction_packet(1, WRITE, bytes([30]) + _word(0xFFF))
    fragment = write[:5]
    assert _send(bus, fragment, 0.0) == b""
    later = 2 * INTER_BYTE_TIMEOUT_S
    for k in range(25):
        assert _send(bus, instruction_packet(2, PING), later + 1e-4 * k) == status_packet(2, 0)
    assert bus.servo(1).goal_ticks() == 2048
    assert _send(bus, b"", 1.0) == b""


def test_a_fragment_without_pause_swallows_what_its_length_claims_and_no_more():
    bus = _bus()
    pings = instruction_packet(2, PING) * 4                           # 24 bytes
    fragment = b"\xff\xff\x01\x10\x03"                               # claims 16 more bytes
    replies = _send(bus, fragment + pings, 0.0)
    # 20 bytes complete the fragment (bad checksum, servo 1 says so), the last ping is answered
    # and none of the swallowed pings comes back later.
    assert replies == status_packet(1, ERROR_CHECKSUM) + status_packet(2, 0)
    assert _send(bus, instruction_packet(3, PING), 0.0) == status_packet(3, 0)


def test_garbage_bad_length_and_extra_header_bytes_are_skipped():
    bus = _bus()
    ping = instruction_packet(2, PING)
    assert _send(bus, b"\x00\x17\xff\xff\x05\x01" + b"\xff" + ping) == status_packet(2, 0)


def test_bad_ids_and_baud_rates_are_refused():
    with pytest.raises(ValueError, match="distinct"):
        ServoBus([Mx64(1), Mx64(1)])
    assert baud_register(3e6) == 252 and baud_register(1e6) == 1 and baud_register(57600) == 34
    assert baud_rate_bps(34) == pytest.approx(57142.9, rel=1e-4)
    with pytest.raises(ValueError):
        baud_register(250000.5 * 7)
