"""The simulated rig in a process of its own, as the hardware is: devices the host only reaches
through their wires.

On a real bench the motors, the scale and the ESP32 are separate devices; a twin that answers
from a thread of the runner's own process shares its GIL with the control loop, and a loaded
host that preempts the twin while it holds the GIL delays the loop. :class:`SimRoom` starts the
whole :class:`~benchrig.sim.bench.SimulatedBench` (world, twins, faults, operator) in a child
process (a fresh interpreter: the parent has threads, so no fork) and talks to it only as the
rig's drivers do: CAN frames over a :class:`~benchrig.devices.unix_can.CanHub` channel, serial
bytes over the twins' ptys (reachable by path from this process), and a small call interface on
a pipe for what a person or the test harness does: the operator's actions, faults, counters, the
rail's log, close. The child ends when the pipe closes (this process gone or closing) and is
killed if it does not; it ignores Ctrl-C (the runner, in this process, stops the run and then
closes it). ``benchrig run`` keeps its twins in process: measured (``benchmarks/bench_mit_loop.py``,
its ``room_`` figures), this arrangement does not make the control loop miss fewer slots.
"""

from __future__ import annotations

import logging
import signal
import socket
import subprocess
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass
from multiprocessing.connection import Connection
from typing import Any

import can

from benchrig.devices.canbus import open_bus
from benchrig.devices.unix_can import UNIX_CAN_INTERFACE
from benchrig.errors import RigError
from benchrig.sim.bench import BenchEndpoints, SimulatedBench
from benchrig.sim.ground_log import Writer

log = logging.getLogger(__name__)

#: How long the child may take to build its bench and answer (spawn + imports + twins).
START_TIMEOUT_S = 30.0
#: How long a call may take (the operator's scale read waits up to 5 s for the display).
CALL_TIMEOUT_S = 30.0


class SimRoomGone(RigError):
    """The simulated rig's process is not there any more (it died, or was closed)."""


# ---- the child --------------------------------------------------------------------------------


class _Served:
    """What the child does on the parent's calls: its bench's operator, scale, faults, counters,
    and the rail's log sent up the pipe."""

    def __init__(self, bench: SimulatedBench, send: Callable[[tuple[Any, ...]], None]) -> None:
        self.bench = bench
        self._send = send

    def perform(self, action: str, params: dict[str, float | str]) -> str:
        return self.bench.operator.perform(action, **params)

    def ask(self, prompt: str) -> str:
        return self.bench.operator.ask(prompt)

    def read_scale(self, peak: bool) -> str:
        return self.bench.operator.read_scale(peak=peak)

    def display(self, peak: bool) -> str:
        return self.bench.scale.display(peak=peak).describe()

    def transcript(self) -> list[tuple[str, str]]:
        return list(self.bench.operator.transcript)

    def arm_fault(self, spec: str) -> str:
        return self.bench.arm_fault(spec).text

    def counters(self) -> dict[str, Any]:
        return self.bench.counters()

    def log_ground(self) -> None:
        def write(topic: str, message: dict[str, Any], log_time_ns: int | None = None) -> None:
            self._send(("ground", topic, message, log_time_ns))

        self.bench.log_ground(write)


def main(fd: int) -> None:
    """The child's main (``python -c``, the pipe's end as ``fd``): read the bench's options,
    build and start it, say where it is, answer calls until the pipe closes, close the bench."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the runner's, in the parent
    conn = Connection(fd)
    try:
        options = conn.recv()
    except (EOFError, OSError):
        return
    _serve(conn, options)


def _serve(conn: Connection, options: dict[str, Any]) -> None:
    lock = threading.Lock()

    def send(message: tuple[Any, ...]) -> None:
        with lock:
            conn.send(message)

    try:
        bench = SimulatedBench(**options, can_interface=UNIX_CAN_INTERFACE).start()
    except BaseException as err:
        send(("failed", _portable(err)))
        return
    try:
        served = _Served(bench, send)
        send(("ready", bench.endpoints))
        while True:
            try:
                name, args = conn.recv()
            except (EOFError, OSError):
                return  # the parent is gone or closing
            if name == "close":
                return
            try:
                send(("reply", getattr(served, name)(*args)))
            except Exception as err:
                send(("raised", _portable(err)))
    finally:
        bench.close()


def _portable(err: BaseException) -> BaseException:
    """``err`` if it crosses the pipe as itself, else a ``RigError`` saying what it was."""
    import pickle

    try:
        pickle.loads(pickle.dumps(err))
        return err
    except Exception:
        return RigError(f"{type(err).__name__}: {err}")


# ---- the parent -------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Reply:
    ok: bool
    value: Any


class SimRoom:
    """The parent's side of the simulated rig in its own process: the surface the runner uses
    of a :class:`SimulatedBench` (endpoints, ``open_bus``, ``operator``, ``scale``,
    ``arm_fault``, ``counters``, ``log_ground``, ``close``), each a call over the pipe."""

    simulated = True

    def __init__(self, **options: Any) -> None:
        mine, theirs = socket.socketpair()
        self._process = subprocess.Popen(
            [sys.executable, "-c", f"from benchrig.sim.host import main; main({theirs.fileno()})"],
            pass_fds=(theirs.fileno(),),
            stdin=subprocess.DEVNULL,
        )
        theirs.close()
        self._conn = Connection(mine.detach())
        self._conn.send(options)
        self._call_lock = threading.Lock()
        self._replies: list[_Reply] = []
        self._replied = threading.Condition()
        self._ground: Writer | None = None
        self._pipe_closed = False
        self._closed = False
        self._endpoints: BenchEndpoints | None = None
        self._started = threading.Event()
        self._start_error: BaseException | None = None
        self._reader = threading.Thread(target=self._read, name="sim-room-pipe", daemon=True)
        self._reader.start()
        self.operator = RoomOperator(self)
        self.scale = RoomScale(self)

    # ---- lifetime -------------------------------------------------------------------------
    def start(self) -> SimRoom:
        """Wait until the child's bench is up (its twins answering); raise what it raised."""
        if not self._started.wait(START_TIMEOUT_S):
            self.close()
            raise SimRoomGone(f"the simulated rig did not start within {START_TIMEOUT_S:.0f} s")
        if self._start_error is not None:
            self.close()
            raise self._start_error
        if self._endpoints is None:
            self.close()
            raise SimRoomGone(
                f"the simulated rig's process ended before it started (exit code "
                f"{self._process.returncode})"
            )
        return self

    def __enter__(self) -> SimRoom:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def alive(self) -> bool:
        """True while the child runs."""
        return self._process.poll() is None

    @property
    def pid(self) -> int:
        """The child's process id."""
        return self._process.pid

    def close(self) -> None:
        """Close the child's bench and wait for it to end (killed if it does not within 3 s;
        safe to call twice)."""
        if self._closed:
            return
        self._closed = True
        try:
            with self._call_lock:
                self._conn.send(("close", ()))
        except (OSError, ValueError):
            pass  # already gone
        try:
            self._process.wait(timeout=3.0)
        except subprocess.TimeoutExpired:
            log.error("the simulated rig's process did not end; killing it")
            self._process.kill()
            self._process.wait(timeout=2.0)
        self._conn.close()
        self._reader.join(timeout=2.0)

    # ---- the pipe -------------------------------------------------------------------------
    def _read(self) -> None:
        """The pipe's reader: the start, call replies, and the rail's log records."""
        try:
            while True:
                message = self._conn.recv()
                kind = message[0]
                if kind == "ground":
                    if self._ground is not None:
                        self._ground(*message[1:])
                elif kind == "ready":
                    self._endpoints = message[1]
                    self._started.set()
                elif kind == "failed":
                    self._start_error = message[1]
                    self._started.set()
                else:
                    with self._replied:
                        self._replies.append(_Reply(kind == "reply", message[1]))
                        self._replied.notify_all()
        except (EOFError, OSError):
            pass
        finally:
            self._started.set()
            with self._replied:
                self._pipe_closed = True
                self._replied.notify_all()

    def _call(self, name: str, *args: Any) -> Any:
        """Call ``name`` in the child and return its result (raise what it raised)."""
        with self._call_lock:
            if self._closed or not self.alive:
                raise SimRoomGone("the simulated rig's process is gone")
            try:
                self._conn.send((name, args))
            except (OSError, ValueError) as err:
                raise SimRoomGone(f"the simulated rig's process is gone: {err}") from err
            with self._replied:
                if not self._replied.wait_for(
                    lambda: self._replies or self._pipe_closed, CALL_TIMEOUT_S
                ):
                    raise SimRoomGone(f"the simulated rig did not answer {name} in time")
                if not self._replies:
                    raise SimRoomGone("the simulated rig's process is gone")
                reply = self._replies.pop(0)
        if not reply.ok:
            raise reply.value
        return reply.value

    # ---- the surface the runner uses --------------------------------------------------------
    @property
    def endpoints(self) -> BenchEndpoints:
        """Where a rig's drivers connect (after :meth:`start`)."""
        if self._endpoints is None:
            raise SimRoomGone("the simulated rig has not started")
        return self._endpoints

    def open_bus(self) -> can.BusABC:
        """A new python-can bus on the motors' channel (the caller shuts it down)."""
        ends = self.endpoints
        return open_bus(ends.can_interface, ends.can_channel)

    def counters(self) -> dict[str, Any]:
        """Frames seen, received and answered per motor, and the node's totals."""
        return dict(self._call("counters"))

    def arm_fault(self, spec: str) -> str:
        """Apply a fault now (its time counts from now); the fault's text."""
        return str(self._call("arm_fault", spec))

    def log_ground(self, write: Writer) -> None:
        """Write the rail's state and its contact and slip events with ``write`` (from this
        process's pipe reader) while the bench runs."""
        self._ground = write
        self._call("log_ground")


class RoomOperator:
    """The child's simulated operator, by call: the surface of ``SimOperator`` the runner uses."""

    def __init__(self, room: SimRoom) -> None:
        self._room = room

    def perform(self, action: str, **params: float | str) -> str:
        return str(self._room._call("perform", action, params))

    def ask(self, prompt: str) -> str:
        return str(self._room._call("ask", prompt))

    def read_scale(self, peak: bool = False) -> str:
        return str(self._room._call("read_scale", peak))

    @property
    def transcript(self) -> list[tuple[str, str]]:
        return list(self._room._call("transcript"))


class RoomScale:
    """The child's scale twin display, by call (what a rehearsing person is shown)."""

    def __init__(self, room: SimRoom) -> None:
        self._room = room

    def display(self, *, peak: bool = False) -> _Described:
        return _Described(str(self._room._call("display", peak)))


@dataclass(frozen=True)
class _Described:
    text: str

    def describe(self) -> str:
        return self.text
