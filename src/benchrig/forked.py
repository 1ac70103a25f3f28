"""A function run on the other core: a forked child prepares, takes its arguments when they are
known, and hands its pickled result back through a pipe.

Used where a user waits on work that splits (the report's figures, a plan's stance searches)
on a machine with more than one core. A child is an optimisation only: where it cannot start
(no ``fork``, one core, threads in this process that a fork would not copy) or it fails, the
caller does the work itself, so a result never depends on whether a child made it. Children
end with ``os._exit`` (no atexit handlers, no flushing of the parent's buffers) and are reaped
by ``result``/``close``.
"""

from __future__ import annotations

import contextlib
import gc
import os
import pickle
import signal
import threading
import time
from collections.abc import Callable
from typing import Any, Generic, TypeVar

T = TypeVar("T")

#: This process's ends of its children's pipes: a later child closes its copies, so that a
#: child sees the end of its arguments when the parent closes them.
_PARENT_FDS: set[int] = set()


def cores() -> int:
    """Cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


#: Looks at the runnable count ``core_free`` takes, and the time between them, s: a task that
#: runs for a moment (a kernel thread, a shell) is not a core taken.
_LOOKS = 3
_LOOK_GAP_S = 0.0005


def runnable_others(looks: int = _LOOKS, gap_s: float = _LOOK_GAP_S) -> int | None:
    """Tasks of other processes runnable now: the fewest of a few looks at Linux's
    ``/proc/loadavg`` (whose count includes this process, running as it reads); None where
    there is no such file."""
    counts = []
    for look in range(looks):
        if look:
            time.sleep(gap_s)
        try:
            with open("/proc/loadavg", encoding="ascii") as file:
                counts.append(int(file.read().split()[3].split("/")[0]) - 1)
        except (OSError, ValueError, IndexError):
            return None
    return max(0, min(counts))


def core_free() -> bool:
    """Another core is (mostly) free now: other processes keep fewer tasks runnable than there
    are cores (``runnable_others``; assumed where it cannot be read). Where each core is
    taken, a second process only shares this one's core and adds its own start: callers then
    do the work themselves."""
    others = runnable_others()
    return others is None or others < cores()


def can_fork() -> bool:
    """A fork is possible and safe here: POSIX, more than one core, and a single thread (a
    fork copies only the calling thread; a lock another one holds would stay held)."""
    return hasattr(os, "fork") and cores() > 1 and threading.active_count() == 1


def _read_all(fd: int) -> bytes:
    chunks = []
    while chunk := os.read(fd, 1 << 20):
        chunks.append(chunk)
    return b"".join(chunks)


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view) :]


class ForkedCall(Generic[T]):
    """``work(*args)`` in a forked child; ``prepare()`` runs in it at once (imports), before
    the arguments are sent with ``submit``."""

    def __init__(self, pid: int, args_fd: int, result_fd: int) -> None:
        self.pid = pid
        self._args_fd: int | None = args_fd
        self._result_fd: int | None = result_fd

    @classmethod
    def start(
        cls, work: Callable[..., T], prepare: Callable[[], object] | None = None
    ) -> ForkedCall[T] | None:
        """The started child, or None where a fork is not possible or safe (``can_fork``)."""
        if not can_fork():
            return None
        args_read, args_write = os.pipe()
        result_read, result_write = os.pipe()
        gc.freeze()  # the child's collections leave the parent's objects alone (fewer copied pages)
        try:
            pid = os.fork()
        except OSError:
            gc.unfreeze()
            for fd in (args_read, args_write, result_read, result_write):
                os.close(fd)
            return None
        if pid == 0:  # the child
            for fd in (args_write, result_read, *_PARENT_FDS):
                os.close(fd)
            _PARENT_FDS.clear()  # the child's own children are its to track
            _child(work, prepare, args_read, result_write)
        gc.unfreeze()
        os.close(args_read)
        os.close(result_write)
        _PARENT_FDS.update((args_write, result_read))
        return cls(pid, args_write, result_read)

    def submit(self, *args: Any) -> None:
        """Send the arguments (the child starts once they are all there)."""
        fd, self._args_fd = self._args_fd, None
        if fd is None:
            raise RuntimeError("arguments already sent")
        try:
            _write_all(fd, pickle.dumps(args, protocol=pickle.HIGHEST_PROTOCOL))
        except OSError:
            pass  # the child has gone: result() says so
        finally:
            _close(fd)

    def result(self) -> T | None:
        """The child's result, waiting for it; None if it failed or died."""
        fd, self._result_fd = self._result_fd, None
        if fd is None:
            return None
        try:
            data = _read_all(fd)
        finally:
            _close(fd)
            self._reap()
        try:
            done, value = pickle.loads(data)  # our own child's bytes
        except (pickle.UnpicklingError, EOFError, ValueError, TypeError, AttributeError):
            return None
        return value if done else None

    def close(self) -> None:
        """Stop the child if it still runs (its result not wanted) and reap it."""
        running = self._result_fd is not None
        for fd in (self._args_fd, self._result_fd):
            if fd is not None:
                _close(fd)
        self._args_fd = self._result_fd = None
        if running:
            with contextlib.suppress(ProcessLookupError):
                os.kill(self.pid, signal.SIGTERM)
            self._reap()

    def _reap(self) -> None:
        with contextlib.suppress(ChildProcessError):
            os.waitpid(self.pid, 0)


def _close(fd: int) -> None:
    _PARENT_FDS.discard(fd)
    os.close(fd)


def _child(
    work: Callable[..., Any], prepare: Callable[[], object] | None, args_fd: int, result_fd: int
) -> None:
    """The child's whole life: prepare, read the arguments, work, write the result, exit."""
    code = 1
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
        if prepare is not None:
            prepare()
        data = _read_all(args_fd)
        if data:
            value = work(*pickle.loads(data))
            _write_all(result_fd, pickle.dumps((True, value), protocol=pickle.HIGHEST_PROTOCOL))
        code = 0
    except BaseException:  # the parent does the work itself instead
        code = 1
    finally:
        os._exit(code)
