"""One writer per output directory: an OS file lock held for the whole run, with a sidecar naming it.

``DIR/.reissner.lock`` is locked with :mod:`filelock` (``flock`` on POSIX): the operating system releases
the lock when its process ends in any way, SIGKILL included, so a dead run never blocks the next one.
``DIR/.reissner.lock.json`` records the holder (pid, host, start time, command) for the message a second
run gets; it is rewritten by each new holder, so a stale one left by a killed run is harmless.
"""

from __future__ import annotations

import json
import os
import socket
import time
from pathlib import Path

__all__ = ["RunLock", "DirectoryLocked", "writer_of", "LOCK_NAME"]

LOCK_NAME = ".reissner.lock"


class DirectoryLocked(RuntimeError):
    """Another live process holds the directory's lock; the message names it."""


def _holder_text(directory: Path) -> str:
    try:
        info = json.loads((directory / f"{LOCK_NAME}.json").read_text())
        return f"pid {info.get('pid')} on {info.get('host')}, started {info.get('started')}" + (
            f" ({info['command']})" if info.get("command") else ""
        )
    except (OSError, ValueError, AttributeError):
        return "a process that has not yet recorded itself"


def _file_lock(directory: Path):
    from filelock import FileLock

    return FileLock(str(directory / LOCK_NAME), timeout=0)


class RunLock:
    """The lock of output directory ``directory`` (created if missing). Use as a context manager or with
    :meth:`acquire` / :meth:`release`; :class:`DirectoryLocked` if a live process holds it."""

    def __init__(self, directory: str | Path, command: str = ""):
        self.directory = Path(directory)
        self.command = command
        self._lock = None

    def acquire(self) -> RunLock:
        from filelock import Timeout

        self.directory.mkdir(parents=True, exist_ok=True)
        lock = _file_lock(self.directory)
        try:
            lock.acquire(timeout=0)
        except Timeout:
            raise DirectoryLocked(
                f"{self.directory} is in use by another reissner run: {_holder_text(self.directory)}; "
                "wait for it to end or choose another --out"
            ) from None
        self._lock = lock
        info = {
            "pid": os.getpid(),
            "host": socket.gethostname(),
            "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "command": self.command,
        }
        sidecar = self.directory / f"{LOCK_NAME}.json"
        tmp = sidecar.with_name(f"{sidecar.name}.{os.getpid()}.tmp")
        tmp.write_text(json.dumps(info))
        os.replace(tmp, sidecar)
        return self

    def release(self) -> None:
        if self._lock is not None:
            (self.directory / f"{LOCK_NAME}.json").unlink(missing_ok=True)
            self._lock.release()
            self._lock = None

    def __enter__(self) -> RunLock:
        return self.acquire()

    def __exit__(self, *exc) -> bool:
        self.release()
        return False


def writer_of(directory: str | Path) -> str | None:
    """Who holds the lock of ``directory`` ("pid … on …, started …"), None if no live process does, or
    "unknown" when this process cannot tell (no write access to the directory, or it holds it itself)."""
    from filelock import Timeout

    directory = Path(directory)
    if not (directory / LOCK_NAME).exists():
        return None
    lock = _file_lock(directory)
    try:
        lock.acquire(timeout=0)
    except Timeout:
        return _holder_text(directory)
    except OSError:
        return "unknown"
    lock.release()
    return None
