"""`rss6 servo-emulator` answers the official dynamixel-sdk client byte for byte over a
pseudo-terminal: ping, read, write, sync write, bulk read, reg write + action, status return
level; a fragment on the wire costs nothing but itself."""
import math
import subprocess
import sys
import time

import dynamixel_sdk.port_handler
import pytest
from dynamixel_sdk import (COMM_NOT_AVAILABLE, COMM_RX_TIMEOUT, COMM_SUCCESS, GroupBulkRead,
                           GroupSyncRead, GroupSyncWrite, PacketHandler, PortHandler)

from models.mx64_firmware import INTER_BYTE_TIMEOUT_S, instruction_packet, status_packet
from rss6.servo_emulator import EmulatorError, ServoEmulator
from rss6.servo_port import PortError, ServoPort

IDS = [1, 2, 3, 4, 5, 6]


@pytest.fixture
def sdk(monkeypatch):
    """(port handler, packet handler, emulator) with the emulator serving a fresh pty."""
    # The SDK waits 2 x LATENCY_TIMER + 2 ms for a reply (34 ms): a Python emulator thread
    # on a loaded 2-core machine can be starved longer than that, so wait 102 ms.
    monkeypatch.setattr(dynamixel_sdk.port_handler, "LATENCY_TIMER", 50)
    # The SDK busy-waits for replies holding the GIL; hand it to the emulator thread often.
    previous_interval = sys.getswitchinterval()
    sys.setswitchinterval(0.0002)
    emulator = ServoEmulator(IDS, time_constant_s=0.02)
    try:
        with ServoPort(emulator) as served:
            port = PortHandler(served.path)
            assert port.openPort()
            try:
                assert port.setBaudRate(1000000)
                yield port, PacketHandler(1.0), emulator
            finally:
                port.closePort()
    finally:
        sys.setswitchinterval(previous_interval)


def test_ping_every_servo_and_a_missing_one(sdk):
    port, packets, _ = sdk
    for servo_id in IDS:
        model, result, error = packets.ping(port, servo_id)
        assert (model, result, error) == (310, COMM_SUCCESS, 0)
    _, result, _ = packets.ping(port, 42)
    assert result == COMM_RX_TIMEOUT


def test_read_and_write(sdk):
    port, packets, emulator = sdk
    position, result, error = packets.read2ByteTxRx(port, 3, 36)
    assert (position, result, error) == (2048, COMM_SUCCESS, 0)
    assert packets.write2ByteTxRx(port, 3, 30, 3000) == (COMM_SUCCESS, 0)
    assert packets.read2ByteTxRx(port, 3, 30)[0] == 3000
    assert emulator.servo(3).table[30] | emulator.servo(3).table[31] << 8 == 3000
    # An alarm (overheating, bit 2) is reported in every status packet while it lasts.
    emulator.servo(3).temperature_C = 90
    assert packets.read2ByteTxRx(port, 3, 36)[1:] == (COMM_SUCCESS, 1 << 2)
    emulator.servo(3).temperature_C = 30
    # A read past the control table is answered with the range error bit.
    _, result, error = packets.read1ByteTxRx(port, 3, 80)
    assert result == COMM_SUCCESS and error & (1 << 3)
    # The model number is read-only: refused with the range error, unchanged.
    assert packets.write2ByteTxRx(port, 3, 0, 1234) == (COMM_SUCCESS, 1 << 3)
    assert packets.read2ByteTxRx(port, 3, 0)[0] == 310


def test_reg_write_then_action(sdk):
    port, packets, emulator = sdk
    for servo_id in (2, 5):
        assert packets.regWriteTxRx(port, servo_id, 30, 2, [0x00, 0x0C]) == (COMM_SUCCESS, 0)
    assert packets.read2ByteTxRx(port, 2, 30)[0] == 2048          # not yet
    assert packets.action(port, 254) == COMM_SUCCESS             # broadcast: no reply
    assert [packets.read2ByteTxRx(port, i, 30)[0] for i in (2, 5)] == [3072, 3072]
    # A unicast ACTION with nothing registered gets the instruction error.
    _, result, error = packets.txRxPacket(port, [0, 0, 2, 2, 0x05, 0])
    assert (result, error) == (COMM_SUCCESS, 1 << 6)


def test_status_return_level(sdk):
    port, packets, _ = sdk
    assert packets.write1ByteTxOnly(port, 4, 16, 1) == COMM_SUCCESS
    assert packets.read2ByteTxRx(port, 4, 36)[1:] == (COMM_SUCCESS, 0)      # reads answered
    assert packets.write2ByteTxRx(port, 4, 30, 2100)[0] == COMM_RX_TIMEOUT  # writes not
    assert packets.read2ByteTxRx(port, 4, 30)[0] == 2100                   # but carried out
    assert packets.write1ByteTxOnly(port, 4, 16, 0) == COMM_SUCCESS
    assert packets.read2ByteTxRx(port, 4, 36)[1] == COMM_RX_TIMEOUT
    # PING is always answered (the SDK's ping() also reads the model number, so send it bare)
    assert packets.txRxPacket(port, [0, 0, 4, 2, 0x01, 0])[1:] == (COMM_SUCCESS, 0)
    assert packets.write1ByteTxRx(port, 4, 16, 2) == (COMM_SUCCESS, 0)


def test_a_fragment_then_valid_packets_over_the_pty(sdk):
    """No deafness, no stale replay, no buffered write carried out."""
    port, packets, emulator = sdk
    write = instruction_packet(1, 0x03, bytes([30, 0xFF, 0x0F]))
    port.writePort(write[:5])
    time.sleep(3 * INTER_BYTE_TIMEOUT_S)
    for _ in range(25):
        assert packets.ping(port, 2)[1:] == (COMM_SUCCESS, 0)
    assert packets.read2ByteTxRx(port, 1, 30)[:2] == (2048, COMM_SUCCESS)
    port.clearPort()
    time.sleep(0.05)
    assert port.readPort(64) == b""                                          # nothing stale


def test_sync_write_moves_servos_with_first_order_response(sdk):
    port, packets, emulator = sdk
    group = GroupSyncWrite(port, packets, 30, 2)
    goals = {servo_id: 2048 + 200 * servo_id for servo_id in IDS}
    for servo_id, goal in goals.items():
        assert group.addParam(servo_id, [goal & 0xFF, goal >> 8])
    start = time.monotonic()
    assert group.txPacket() == COMM_SUCCESS
    time.sleep(0.05)
    for servo_id, goal in goals.items():
        position, result, _ = packets.read2ByteTxRx(port, servo_id, 36)
        elapsed = time.monotonic() - start
        assert result == COMM_SUCCESS
        # Between the first-order response at the time of the write and now.
        low = 2048 + (goal - 2048) * (1 - math.exp(-0.04 / 0.02)) - 1
        high = 2048 + (goal - 2048) * (1 - math.exp(-elapsed / 0.02)) + 1
        assert low <= position <= high


def test_bulk_read_of_position_speed_load_and_current(sdk):
    port, packets, emulator = sdk
    for servo in emulator.servos:
        servo.position_ticks = 1000.0 + servo.id
        assert servo.write(30, bytes([(1000 + servo.id) & 0xFF, (1000 + servo.id) >> 8])) == 0
    group = GroupBulkRead(port, packets)
    for servo_id in IDS:
        assert group.addParam(servo_id, 36, 6)
    group.makeParam()
    # dynamixel-sdk 4.1.0: GroupBulkRead.txRxPacket() raises TypeError with Protocol 1.0,
    # so send with the packet handler and receive with the group.
    assert packets.bulkReadTx(port, group.param, 3 * len(IDS)) == COMM_SUCCESS
    assert group.rxPacket() == COMM_SUCCESS
    for servo_id in IDS:
        assert group.isAvailable(servo_id, 36, 6)
        assert group.getData(servo_id, 36, 2) == 1000 + servo_id
        assert group.getData(servo_id, 38, 2) == 0        # at rest
        assert group.getData(servo_id, 40, 2) == 0
    current, result, _ = packets.read2ByteTxRx(port, 1, 68)
    assert (current, result) == (2048, COMM_SUCCESS)


def test_sync_read_is_not_part_of_protocol_1(sdk):
    port, packets, _ = sdk
    group = GroupSyncRead(port, packets, 36, 2)
    group.addParam(1)
    assert group.txRxPacket() == COMM_NOT_AVAILABLE


def test_command_prints_its_pty_and_serves_the_sdk():
    process = subprocess.Popen([sys.executable, "-m", "rss6.cli", "servo-emulator",
                                "--duration", "20"], stdout=subprocess.PIPE, text=True)
    try:
        path = process.stdout.readline().strip()
        assert path.startswith("/dev/pts/")
        port = PortHandler(path)
        assert port.openPort()
        model, result, _ = PacketHandler(1.0).ping(port, 6)
        port.closePort()
        assert (model, result) == (310, COMM_SUCCESS)
    finally:
        process.terminate()
        assert process.wait(timeout=10) == 0


def test_bad_ids_are_refused():
    with pytest.raises(EmulatorError, match="distinct"):
        ServoEmulator([1, 1, 2])


@pytest.mark.parametrize("value", ["0", "-0.1"])
def test_a_time_constant_that_is_not_positive_is_refused_in_one_line(value):
    result = subprocess.run([sys.executable, "-m", "rss6.cli", "servo-emulator",
                             "--time-constant", value], capture_output=True, text=True, timeout=30)
    assert result.returncode == 2
    assert result.stdout.strip().splitlines() == [
        f"servo-emulator: time constant must be positive, got {float(value)} s"]


def test_an_existing_file_as_link_is_refused_and_kept(tmp_path):
    taken = tmp_path / "taken"
    taken.write_text("keep me")
    result = subprocess.run([sys.executable, "-m", "rss6.cli", "servo-emulator",
                             "--link", str(taken)], capture_output=True, text=True, timeout=30)
    assert result.returncode == 2
    assert result.stdout.strip().splitlines() == [
        f"servo-emulator: --link {taken}: a file is already there (remove it or choose another path)"]
    assert taken.read_text() == "keep me"
    with pytest.raises(PortError, match="does not exist"):
        ServoPort(ServoEmulator(), link=str(tmp_path / "no" / "link"))


def test_the_link_is_made_and_removed_on_sigterm(tmp_path):
    link = tmp_path / "dxl"
    process = subprocess.Popen([sys.executable, "-m", "rss6.cli", "servo-emulator",
                                "--link", str(link)], stdout=subprocess.PIPE, text=True)
    try:
        path = process.stdout.readline().strip()
        assert link.is_symlink() and str(link.resolve()) == path
    finally:
        process.terminate()
        assert process.wait(timeout=10) == 0
    assert not link.exists() and not link.is_symlink()
