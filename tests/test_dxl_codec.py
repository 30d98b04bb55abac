"""Dynamixel Protocol 1.0 codec (fmus/bus/dxl_protocol1.c): packets from the ROBOTIS e-manual,
round trips of every instruction, resynchronisation, and sanitizer-built fuzz runs of the
parser and of the host end against the simulated servos."""
import ctypes
import random
import shutil
import subprocess

import pytest

from cosim.master.paths import BUILD_DIR, REPO_ROOT

LIB = ctypes.CDLL(str(BUILD_DIR / "lib" / "libdxl_protocol1.so"))
MAX_PARAMS = 253
MAX_PACKET = MAX_PARAMS + 6
NEED_MORE, PACKET, BAD_CHECKSUM = 0, 1, 2
DECODE_OK = 0


class Packet(ctypes.Structure):
    _fields_ = [("id", ctypes.c_uint8), ("code", ctypes.c_uint8), ("n_params", ctypes.c_uint8),
                ("params", ctypes.c_uint8 * MAX_PARAMS)]


class Parser(ctypes.Structure):
    _fields_ = [("buffer", ctypes.c_uint8 * MAX_PACKET), ("start", ctypes.c_size_t),
                ("fill", ctypes.c_size_t), ("emitted_bytes", ctypes.c_size_t),
                ("discarded_bytes", ctypes.c_ulong), ("bad_checksums", ctypes.c_ulong)]


class BulkEntry(ctypes.Structure):
    _fields_ = [("id", ctypes.c_uint8), ("address", ctypes.c_uint8), ("length", ctypes.c_uint8)]


def _out():
    return (ctypes.c_uint8 * MAX_PACKET)()


def _bytes(buffer, size):
    return bytes(buffer[:size])


def _u8array(data):
    return (ctypes.c_uint8 * max(1, len(data)))(*data)


for name in ("dxl_encode_packet", "dxl_encode_ping", "dxl_encode_read", "dxl_encode_write",
             "dxl_encode_sync_write", "dxl_encode_bulk_read", "dxl_encode_status"):
    getattr(LIB, name).restype = ctypes.c_size_t
LIB.dxl_checksum.restype = ctypes.c_uint8


def encode_ping(servo_id):
    out = _out()
    return _bytes(out, LIB.dxl_encode_ping(servo_id, out, MAX_PACKET))


def encode_read(servo_id, address, length):
    out = _out()
    return _bytes(out, LIB.dxl_encode_read(servo_id, address, length, out, MAX_PACKET))


def encode_write(servo_id, address, data):
    out = _out()
    size = LIB.dxl_encode_write(servo_id, address, _u8array(data), ctypes.c_size_t(len(data)),
                                out, MAX_PACKET)
    return _bytes(out, size)


def encode_sync_write(address, length, blocks):
    ids = [servo_id for servo_id, _ in blocks]
    data = [byte for _, block in blocks for byte in block]
    out = _out()
    size = LIB.dxl_encode_sync_write(address, length, _u8array(ids), _u8array(data),
                                     ctypes.c_size_t(len(blocks)), out, MAX_PACKET)
    return _bytes(out, size)


def encode_bulk_read(entries):
    array = (BulkEntry * len(entries))(*[BulkEntry(i, a, n) for i, a, n in entries])
    out = _out()
    return _bytes(out, LIB.dxl_encode_bulk_read(array, ctypes.c_size_t(len(entries)), out,
                                                MAX_PACKET))


def encode_status(servo_id, error, params):
    out = _out()
    size = LIB.dxl_encode_status(servo_id, error, _u8array(params), ctypes.c_size_t(len(params)),
                                 out, MAX_PACKET)
    return _bytes(out, size)


def parse(stream, chunk=None, reject=lambda packet: False):
    """All events of a byte stream: list of ("packet", id, code, params) / ("bad",)."""
    parser = Parser()
    LIB.dxl_parser_reset(ctypes.byref(parser))
    packet = Packet()
    events = []
    chunk = chunk or max(1, len(stream))
    pieces = [stream[i:i + chunk] for i in range(0, len(stream), chunk)] + [b""]
    for piece in pieces:
        buffer = _u8array(piece)
        offset = 0
        while True:
            used = ctypes.c_size_t(0)
            rest = ctypes.cast(ctypes.byref(buffer, offset), ctypes.POINTER(ctypes.c_uint8))
            event = LIB.dxl_parser_feed(ctypes.byref(parser), rest,
                                        ctypes.c_size_t(len(piece) - offset),
                                        ctypes.byref(used), ctypes.byref(packet))
            offset += used.value
            if event == NEED_MORE:
                assert offset == len(piece)
                break
            if event == BAD_CHECKSUM:
                events.append(("bad",))
                continue
            decoded = ("packet", packet.id, packet.code, bytes(packet.params[:packet.n_params]))
            if reject(decoded):
                LIB.dxl_parser_reject_last(ctypes.byref(parser))
            else:
                events.append(decoded)
    while LIB.dxl_parser_give_up_partial(ctypes.byref(parser)):
        events += [e for e in parse_rest(parser, packet)]
    return events


def parse_rest(parser, packet):
    events = []
    while True:
        used = ctypes.c_size_t(0)
        event = LIB.dxl_parser_feed(ctypes.byref(parser), None, ctypes.c_size_t(0),
                                    ctypes.byref(used), ctypes.byref(packet))
        if event == NEED_MORE:
            return events
        if event == PACKET:
            events.append(("packet", packet.id, packet.code,
                           bytes(packet.params[:packet.n_params])))


def decoded(stream):
    [event] = parse(stream)
    return event


# ---- known packets from the ROBOTIS e-manual (Protocol 1.0 page) ----------------------------

def test_ping_matches_manual():
    assert encode_ping(1) == bytes.fromhex("FFFF010201FB")
    assert encode_status(1, 0, []) == bytes.fromhex("FFFF010200FC")


def test_read_and_status_match_manual():
    # Read the internal temperature (address 0x2B, 1 byte) of ID 1; the answer is 0x20 (32 °C).
    assert encode_read(1, 0x2B, 1) == bytes.fromhex("FFFF0104022B01CC")
    assert encode_status(1, 0, [0x20]) == bytes.fromhex("FFFF01030020DB")


def test_write_matches_manual():
    # Broadcast: set the ID (address 3) to 1.
    out = _out()
    size = LIB.dxl_encode_write(0xFE, 3, _u8array([1]), ctypes.c_size_t(1), out, MAX_PACKET)
    assert _bytes(out, size) == bytes.fromhex("FFFFFE04030301F6")


def test_sync_write_matches_manual():
    # Goal position and moving speed (address 0x1E, 4 bytes) of IDs 0..3.
    blocks = [(0, [0x10, 0x00, 0x50, 0x01]), (1, [0x20, 0x02, 0x60, 0x03]),
              (2, [0x30, 0x00, 0x70, 0x01]), (3, [0x20, 0x02, 0x80, 0x03])]
    expected = bytes.fromhex("FFFFFE18831E04" "0010005001" "0120026003" "0230007001"
                             "0320028003" "12")
    assert encode_sync_write(0x1E, 4, blocks) == expected


def test_bulk_read_matches_manual():
    # 2 bytes from 0x1E of ID 1 and 2 bytes from 0x24 of ID 2.
    assert encode_bulk_read([(1, 0x1E, 2), (2, 0x24, 2)]) == bytes.fromhex("FFFFFE0992000201"
                                                                           "1E0202241D")


def test_checksum_is_inverted_low_byte_of_sum():
    body = bytes([1, 4, 2, 0x2B, 1])
    assert LIB.dxl_checksum(_u8array(body), ctypes.c_size_t(len(body))) == (~sum(body)) & 0xFF


# ---- round trips ---------------------------------------------------------------------------

def test_round_trip_every_instruction():
    rng = random.Random(4)
    for _ in range(50):
        servo_id = rng.randrange(0, 254)
        address = rng.randrange(0, 256)
        data = [rng.randrange(256) for _ in range(rng.randrange(1, 40))]
        assert decoded(encode_ping(servo_id)) == ("packet", servo_id, 0x01, b"")
        assert decoded(encode_read(servo_id, address, 6)) == ("packet", servo_id, 0x02,
                                                              bytes([address, 6]))
        assert decoded(encode_write(servo_id, address, data)) == (
            "packet", servo_id, 0x03, bytes([address] + data))
        assert decoded(encode_status(servo_id, 0x24, data)) == ("packet", servo_id, 0x24,
                                                                bytes(data))
        blocks = [(k + 1, [rng.randrange(256), rng.randrange(256)]) for k in range(6)]
        event = decoded(encode_sync_write(30, 2, blocks))
        assert event[:3] == ("packet", 0xFE, 0x83)
        assert event[3] == bytes([30, 2] + [b for i, d in blocks for b in [i] + d])
        entries = [(k + 1, 36, 6) for k in range(6)]
        event = decoded(encode_bulk_read(entries))
        assert event[:3] == ("packet", 0xFE, 0x92)
        assert event[3] == bytes([0] + [b for i, a, n in entries for b in (n, i, a)])


def _packet_struct(servo_id, code, params):
    packet = Packet()
    packet.id, packet.code, packet.n_params = servo_id, code, len(params)
    for i, byte in enumerate(params):
        packet.params[i] = byte
    return packet


def test_sync_write_and_bulk_read_interpretation():
    event = decoded(encode_sync_write(30, 2, [(k, [k, 2 * k]) for k in range(1, 7)]))
    packet = _packet_struct(*event[1:])
    address, length, n = ctypes.c_uint8(), ctypes.c_uint8(), ctypes.c_size_t()
    assert LIB.dxl_decode_sync_write(ctypes.byref(packet), ctypes.byref(address),
                                     ctypes.byref(length), ctypes.byref(n)) == DECODE_OK
    assert (address.value, length.value, n.value) == (30, 2, 6)
    # A SYNC_WRITE whose body is not a whole number of blocks is refused.
    bad = _packet_struct(0xFE, 0x83, [30, 2, 1, 0])
    assert LIB.dxl_decode_sync_write(ctypes.byref(bad), ctypes.byref(address),
                                     ctypes.byref(length), ctypes.byref(n)) != DECODE_OK
    event = decoded(encode_bulk_read([(3, 36, 6), (4, 68, 2)]))
    packet = _packet_struct(*event[1:])
    entries = (BulkEntry * 8)()
    assert LIB.dxl_decode_bulk_read(ctypes.byref(packet), entries, ctypes.c_size_t(8),
                                    ctypes.byref(n)) == DECODE_OK
    assert [(e.id, e.address, e.length) for e in entries[:n.value]] == [(3, 36, 6), (4, 68, 2)]
    # Too many entries for the caller's array: refused, nothing written past it.
    assert LIB.dxl_decode_bulk_read(ctypes.byref(packet), entries, ctypes.c_size_t(1),
                                    ctypes.byref(n)) != DECODE_OK


def test_encoders_refuse_what_does_not_fit():
    out = (ctypes.c_uint8 * 5)()
    assert LIB.dxl_encode_ping(1, out, ctypes.c_size_t(5)) == 0           # needs 6 bytes
    assert LIB.dxl_encode_packet(0xFF, 1, None, ctypes.c_size_t(0), _out(), MAX_PACKET) == 0
    too_many = _u8array([0] * 254)
    assert LIB.dxl_encode_status(1, 0, too_many, ctypes.c_size_t(254), _out(), MAX_PACKET) == 0


# ---- stream behaviour ----------------------------------------------------------------------

def test_garbage_truncation_and_resync():
    good = encode_status(3, 0, [1, 2, 3, 4, 5, 6])
    other = encode_status(4, 0, [7, 8])
    corrupted = bytearray(good)
    corrupted[6] ^= 0x40
    truncated = good[:7]
    stream = b"\x00\x13\xff" + bytes(corrupted) + truncated + b"\xff\xff" + other
    for chunk in (1, 3, len(stream)):
        events = parse(stream, chunk=chunk)
        assert ("packet", 4, 0, bytes([7, 8])) in events
        assert ("packet", 3, 0, bytes([1, 2, 3, 4, 5, 6])) not in events
        assert ("bad",) in events


def test_overlong_length_does_not_swallow_the_next_packet():
    # A corrupted LEN claims more bytes than the packet has: the real packets after it
    # must still be found (the parser rescans what the bogus candidate swallowed).
    first = bytearray(encode_status(1, 0, [10, 11]))
    first[3] = 40
    second = encode_status(2, 0, [20, 21])
    third = encode_status(3, 0, [30, 31])
    events = parse(bytes(first) + second + third, chunk=2)
    assert [e for e in events if e[0] == "packet"] == [("packet", 2, 0, bytes([20, 21])),
                                                     ("packet", 3, 0, bytes([30, 31]))]


def test_rejected_packet_is_rescanned():
    # A bogus packet that happens to pass its checksum but hides a real one: the caller
    # rejects it and the real one inside is still found.
    inner = encode_status(5, 0, [1, 2])
    prefix = bytes([0xFF, 0xFF, 7, len(inner) + 3, 0])
    body = prefix[2:] + inner
    bogus = prefix + inner + bytes([(~sum(body)) & 0xFF])
    events = parse(bogus, reject=lambda e: e[1] == 7)
    assert events == [("packet", 5, 0, bytes([1, 2]))]


@pytest.mark.parametrize("driver,sources", [
    # the stream parser on random, mutated and garbage-laden streams
    ("fuzz_parser", ["dxl_protocol1.c"]),
    # the host end against the simulated servos under random configurations and faults:
    # failed replies == injected faults, nothing delivered from a bad packet
    ("fuzz_bus", ["dxl_protocol1.c", "bus_model.c", "bus_sim.c"]),
])
def test_fuzz_under_sanitizers(tmp_path, driver, sources):
    compiler = shutil.which("cc") or shutil.which("gcc")
    binary = tmp_path / driver
    bus_dir = REPO_ROOT / "fmus/bus"
    subprocess.run([compiler, "-std=c99", "-O1", "-g", "-Wall", "-Wextra", "-Werror",
                    "-fsanitize=address,undefined", "-fno-sanitize-recover=all",
                    f"-I{bus_dir}", "-o", str(binary), str(bus_dir / "tools" / f"{driver}.c"),
                    *[str(bus_dir / source) for source in sources], "-lm"], check=True)
    result = subprocess.run([str(binary), "20260", "1.0"], capture_output=True, text=True,
                            timeout=60)
    assert result.returncode == 0, result.stdout + result.stderr
    assert result.stdout.startswith("ok"), result.stdout
    figures = dict(item.split("=") for item in result.stdout.split()[1:])
    assert int(figures.get("iterations", figures.get("cycles", 0))) > 1000, result.stdout
