"""Temporary folders of this process, removed when it ends, so no run leaves anything in the
temp folder: FMU extractions, the results of a failed run without an output folder, a
virtual robot's scratch. A process ended by SIGINT or SIGTERM under `rss6` still ends
through Python's exit handlers (rss6/cli.py); only SIGKILL leaves them."""
from __future__ import annotations

import atexit
import shutil
import tempfile
from pathlib import Path

_FOLDERS: list[str] = []


def scratch_folder(prefix: str) -> Path:
    """A new folder in the temp folder, removed at the process's exit."""
    folder = tempfile.mkdtemp(prefix=prefix)
    _FOLDERS.append(folder)
    return Path(folder)


@atexit.register
def _remove() -> None:
    while _FOLDERS:
        shutil.rmtree(_FOLDERS.pop(), ignore_errors=True)
