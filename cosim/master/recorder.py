"""The recorder and the real-time timer of an execution (observers of the stepping loop, as
libcosim separates them from the algorithm).

:class:`Recorder` keeps rows as compact NumPy records in chunks and writes each full chunk to
an unlinked temporary file, so a run holds one chunk in memory however long it is; its
results are that file mapped copy-on-write. :class:`RealTimeTimer` paces the ticks to the
wall clock and counts how late they were.
"""
from __future__ import annotations

import tempfile
import time as wallclock
from typing import Sequence

import numpy as np

CHUNK_ROWS = 4096
_KINDS = {"Real": np.float64, "Integer": np.int64, "Boolean": np.bool_, "String": "U64"}


def record_dtype(columns: Sequence[tuple[str, str]]) -> np.dtype:
    """The results' dtype: ``time`` and one field per (qualified name, FMI type)."""
    return np.dtype([("time", np.float64)] + [(name, _KINDS[kind]) for name, kind in columns])


class Recorder:
    """Rows of one run, streamed to disk a chunk at a time.

    Parameters
    ----------
    dtype : numpy dtype
        The row type (:func:`record_dtype`).
    chunk_rows : int
        Rows held in memory before they are written out.
    """

    def __init__(self, dtype: np.dtype, chunk_rows: int = CHUNK_ROWS):
        self.dtype = np.dtype(dtype)
        self._chunk = np.zeros(chunk_rows, self.dtype)
        self._filled = 0
        self._written = 0
        self._file = tempfile.TemporaryFile(prefix="rss6-record-")

    def append(self, row: tuple) -> None:
        """Add one row (``(time, value, ...)`` in the dtype's field order)."""
        self._chunk[self._filled] = row
        self._filled += 1
        if self._filled == len(self._chunk):
            self._flush()

    def _flush(self) -> None:
        if self._filled:
            self._file.write(self._chunk[:self._filled].tobytes())
            self._written += self._filled
            self._filled = 0

    def results(self) -> np.ndarray:
        """Every row so far, mapped from the file copy-on-write (the file goes with the array)."""
        self._flush()
        if not self._written:
            return np.zeros(0, self.dtype)
        self._file.flush()
        return np.memmap(self._file, self.dtype, mode="c", shape=(self._written,)).view(np.ndarray)


class RealTimeTimer:
    """Holds tick n until n base steps of wall time have passed since :meth:`start`.

    Attributes
    ----------
    overruns : int
        Ticks that finished later than one base step behind the wall clock.
    max_lateness_s : float
        Largest lag behind the wall clock.
    """

    def __init__(self, base_step_s: float):
        self.base_step_s = base_step_s
        self.overruns = 0
        self.max_lateness_s = 0.0
        self._started = wallclock.perf_counter()

    def start(self) -> None:
        self._started = wallclock.perf_counter()

    def wait(self, tick: int) -> None:
        """Sleep until tick·h after the start, or note how late tick is."""
        lateness = wallclock.perf_counter() - self._started - tick * self.base_step_s
        if lateness > 0.0:
            if lateness > self.base_step_s:
                self.overruns += 1
            self.max_lateness_s = max(self.max_lateness_s, lateness)
        else:
            wallclock.sleep(-lateness)
