"""The I/O end of an emulated servo bus: a pseudo-terminal (or a given tty), its link, its loop.

A *servo end* is any object with ``receive(data, now_s) -> [(delay_s, bytes), ...]`` (the
status bytes to send, each after its delay) and ``idle(now_s) -> seconds or None`` (work to
do while no bytes come, and how long to wait at most before calling it again).
:class:`ServoPort` feeds it the bytes a host writes and writes its answers back; the
servo ends are ``rss6 servo-emulator`` (first-order servos) and ``rss6 virtual-robot``
(a plant FMU). Pure Python: ``os.openpty`` and ``termios``; no pyserial.
"""
from __future__ import annotations

import os
import select
import signal
import termios
import threading
import time
import tty

BAUD_CONSTANTS = {rate: getattr(termios, f"B{rate}") for rate in
                  (9600, 19200, 38400, 57600, 115200, 230400, 460800, 500000, 576000, 921600,
                   1000000, 2000000, 3000000, 4000000) if hasattr(termios, f"B{rate}")}
POLL_S = 0.02
SLEEP_FLOOR_S = 50e-6     # return delays shorter than this are not slept (the pty's own latency)


class PortError(RuntimeError):
    """The port cannot start (device missing, unsupported baud rate, link path taken)."""

    exit_status = 2     # the command line's status for bad input (rss6.cli)


def check_link(path: str) -> None:
    """Refuse a link path that exists, unless it is a dangling symlink (a killed run's).

    Raises
    ------
    PortError
        One line naming the path and what is there.
    """
    if os.path.islink(path) and not os.path.exists(path):
        return
    if os.path.lexists(path):
        kind = "a symlink" if os.path.islink(path) else "a file" if os.path.isfile(path) \
            else "a directory" if os.path.isdir(path) else "something"
        raise PortError(f"--link {path}: {kind} is already there (remove it or choose another path)")
    parent = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(parent):
        raise PortError(f"--link {path}: folder {parent} does not exist")


class ServoPort:
    """A pseudo-terminal (or the tty `device`) served by `servo_end`.

    ``path`` is what a client opens; with `link`, a symlink to it there too (removed by
    :meth:`stop`). :meth:`serve_forever` (or :meth:`start` for a background thread) answers
    until :meth:`request_stop`.
    """

    def __init__(self, servo_end, device: str | None = None, baud: int = 1000000,
                 link: str | None = None, clock=time.monotonic):
        self.servo_end = servo_end
        self.clock = clock
        self._stop = threading.Event()
        self._thread = None
        self.link = None
        if link is not None:
            check_link(link)
        if device is None:
            self.fd, self._slave_fd = os.openpty()
            tty.setraw(self._slave_fd)  # the client may reconfigure it; raw is the default
            self.path = os.ttyname(self._slave_fd)
        else:
            if baud not in BAUD_CONSTANTS:
                raise PortError(f"--baud {baud} is not a termios rate: {sorted(BAUD_CONSTANTS)}")
            try:
                self.fd = os.open(device, os.O_RDWR | os.O_NOCTTY)
            except OSError as error:
                raise PortError(f"cannot open --device {device}: {error.strerror}") from None
            tty.setraw(self.fd)
            attributes = termios.tcgetattr(self.fd)
            attributes[4] = attributes[5] = BAUD_CONSTANTS[baud]
            termios.tcsetattr(self.fd, termios.TCSANOW, attributes)
            self._slave_fd = None
            self.path = device
        if link is not None:
            if os.path.islink(link):
                os.unlink(link)             # dangling (check_link let it through)
            os.symlink(self.path, link)
            self.link = link

    def serve_forever(self) -> None:
        while not self._stop.is_set():
            wait_s = self.servo_end.idle(self.clock())
            wait_s = POLL_S if wait_s is None else min(max(wait_s, 0.0), POLL_S)
            ready, _, _ = select.select([self.fd], [], [], wait_s)
            if not ready:
                continue
            try:
                data = os.read(self.fd, 4096)
            except OSError:
                time.sleep(POLL_S)  # no client on the other side right now
                continue
            for delay_s, reply in self.servo_end.receive(data, self.clock()):
                if delay_s >= SLEEP_FLOOR_S:
                    time.sleep(delay_s)
                os.write(self.fd, reply)

    def request_stop(self) -> None:
        """Make serve_forever return (safe from signal handlers and other threads)."""
        self._stop.set()

    def start(self) -> "ServoPort":
        self._thread = threading.Thread(target=self.serve_forever, name="servo-port",
                                        daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop serving, close the tty, remove the link. Idempotent."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
            self._thread = None
        for fd in (self.fd, self._slave_fd):
            if fd is not None:
                os.close(fd)
        self.fd = self._slave_fd = None
        if self.link is not None and os.path.islink(self.link):
            os.unlink(self.link)
        self.link = None

    def __enter__(self) -> "ServoPort":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()


def serve_until_signal(port: ServoPort, duration_s: float | None = None) -> None:
    """Print the port's path, serve until SIGINT/SIGTERM (or `duration_s`), then stop."""
    previous = {sig: signal.signal(sig, lambda *_: port.request_stop())
                for sig in (signal.SIGINT, signal.SIGTERM)}
    print(port.path, flush=True)
    if duration_s is not None:
        timer = threading.Timer(duration_s, port.request_stop)
        timer.daemon = True
        timer.start()
    try:
        port.serve_forever()
    finally:
        port.stop()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
