"""Where a recording goes: an .rrd file, a spawned viewer, a running viewer, a served endpoint.

``open_recording(target, ...)`` returns a ``Recording`` whose stream is wired to every sink of the
target before anything is logged. Files are written to a temporary name and moved into place
on ``close()``. A viewer we spawn, and a gRPC endpoint we serve, listen on 127.0.0.1 unless the
target names another address (the Rerun defaults bind every interface). Nothing here needs a
display unless ``spawn`` is asked for.
"""

from __future__ import annotations

import contextlib
import logging
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import urllib.parse
import uuid
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import IO, Self

import rerun as rr
import rerun.blueprint as rrb

from benchrig.errors import InputError

log = logging.getLogger(__name__)

APPLICATION_ID = "benchrig"
DEFAULT_VIEWER_PORT = 9876
LOOPBACK = "127.0.0.1"
#: How long a spawned viewer may take to start listening.
SPAWN_TIMEOUT_S = 15.0
_URL_SCHEMES = ("rerun://", "rerun+http://", "rerun+https://")

#: Viewers this process spawned (kept referenced: they outlive the run, like ``rr.spawn``).
_SPAWNED: list[subprocess.Popen[bytes]] = []


class ViewerError(InputError):
    """The Rerun output cannot be set up (no viewer binary, no display, bad URL, bad path)."""


@dataclass(frozen=True)
class ViewerTarget:
    """Any combination of outputs for one recording; the default is none of them.

    ``spawn`` starts a native viewer (it needs a display) listening on ``bind``:``viewer_port``;
    ``connect`` streams to a running viewer or server (``rerun+http://HOST:PORT/proxy``);
    ``serve_port`` hosts a gRPC endpoint on ``bind`` for viewers to connect to later.
    """

    save: Path | None = None
    spawn: bool = False
    connect: str | None = None
    serve_port: int | None = None
    bind: str = LOOPBACK
    viewer_port: int = DEFAULT_VIEWER_PORT
    viewer_executable: str | None = None

    @classmethod
    def from_cli(
        cls,
        *,
        view: bool = False,
        save: Path | None = None,
        connect: str | None = None,
        bind: str = LOOPBACK,
        viewer_port: int = DEFAULT_VIEWER_PORT,
    ) -> ViewerTarget | None:
        """From ``--view``, ``--rerun-save FILE`` and ``--rerun-connect URL``; None if none.

        ``bind`` is where a spawned viewer listens (loopback unless the operator asks).
        """
        target = cls(save=save, spawn=view, connect=connect, bind=bind, viewer_port=viewer_port)
        return None if target.empty else target

    @property
    def empty(self) -> bool:
        """No output asked for."""
        return (
            self.save is None
            and not self.spawn
            and self.connect is None
            and self.serve_port is None
        )

    def describe(self) -> str:
        """The outputs in words, for the CLI."""
        parts = []
        if self.save is not None:
            parts.append(f"file {self.save}")
        if self.spawn:
            parts.append(f"viewer on {self.bind}:{self.viewer_port}")
        if self.connect is not None:
            parts.append(f"viewer at {self.connect}")
        if self.serve_port is not None:
            parts.append(f"served on rerun+http://{self.bind}:{self.serve_port}/proxy")
        return ", ".join(parts) or "nowhere"


class Recording:
    """A recording stream wired to a target's sinks; ``close()`` finishes every output."""

    def __init__(self, rec: rr.RecordingStream, save: Path | None, temporary: Path | None) -> None:
        self.rec = rec
        self.save = save
        self._temporary = temporary
        self._closed = False

    def close(self, timeout_s: float = 30.0) -> None:
        """Flush, disconnect every sink (the file gets its footer), move the file into place.

        Safe to call twice.
        """
        if self._closed:
            return
        self._closed = True
        problem: str | None = None
        try:
            self.rec.flush(timeout_sec=timeout_s)
        except RuntimeError as err:  # a gRPC sink that lost (or never had) its viewer
            problem = str(err)
        self.rec.disconnect()
        if self._temporary is not None and self.save is not None:
            os.replace(self._temporary, self.save)
        if problem is not None:
            where = f" (the file {self.save} is complete)" if self.save is not None else ""
            raise ViewerError(f"the Rerun viewer did not get everything: {problem}{where}")

    def discard(self) -> None:
        """Close without keeping a half-written file (after an error)."""
        if self._closed:
            return
        self._closed = True
        self.rec.disconnect()
        if self._temporary is not None:
            with contextlib.suppress(FileNotFoundError):
                self._temporary.unlink()

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc_type is None:
            self.close()
        else:
            self.discard()


def open_recording(
    target: ViewerTarget,
    blueprint: rrb.Blueprint,
    *,
    application_id: str = APPLICATION_ID,
    name: str | None = None,
) -> Recording:
    """A new recording stream sending to every output of ``target``, with ``blueprint``."""
    if target.empty:
        raise ViewerError(
            "no Rerun output asked for: give a file to save, a viewer to spawn or a URL"
        )
    rec = rr.RecordingStream(application_id, recording_id=uuid.uuid4(), make_default=False)
    temporary: Path | None = None
    try:
        temporary = _temporary_beside(target.save) if target.save is not None else None
        rec.set_sinks(*_sinks(target, temporary), default_blueprint=blueprint)
    except BaseException:
        rec.disconnect()
        if temporary is not None:
            with contextlib.suppress(FileNotFoundError):
                temporary.unlink()
        raise
    if name:
        rec.send_recording_name(name)
    return Recording(rec, target.save, temporary)


def _sinks(
    target: ViewerTarget, temporary: Path | None
) -> list[rr.FileSink | rr.GrpcSink | rr.GrpcServerSink]:
    """One sink per output of ``target`` (a file is written under ``temporary`` first)."""
    sinks: list[rr.FileSink | rr.GrpcSink | rr.GrpcServerSink] = []
    if temporary is not None:
        sinks.append(rr.FileSink(temporary))
    if target.spawn:
        sinks.append(rr.GrpcSink(spawn_viewer(target)))
    if target.connect is not None:
        sinks.append(rr.GrpcSink(_checked_url(target.connect)))
    if target.serve_port is not None:
        sinks.append(rr.GrpcServerSink(bind_ip=target.bind, port=target.serve_port))
    return sinks


def _temporary_beside(path: Path) -> Path:
    """A fresh hidden name in the file's folder (the sink creates it, with the usual mode)."""
    folder = path.parent
    if path.is_dir():
        raise ViewerError(f"{path}: is a directory, not a recording file")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ViewerError(f"{path}: cannot write the recording there ({err.strerror})") from err
    if not os.access(folder, os.W_OK):
        raise ViewerError(f"{path}: cannot write the recording there (folder not writable)")
    return folder / f".{path.name}.{uuid.uuid4().hex[:8]}.partial"


def _url_port(url: str, parsed: urllib.parse.SplitResult) -> int:
    try:
        return parsed.port or (443 if parsed.scheme == "rerun+https" else DEFAULT_VIEWER_PORT)
    except ValueError as err:
        raise ViewerError(f"viewer URL {url!r}: bad port ({err})") from err


def _checked_url(url: str) -> str:
    """A Rerun gRPC URL with something listening behind it (else the SDK would wait seconds
    to connect, then drop the data)."""
    parsed = urllib.parse.urlsplit(url)
    if not url.startswith(_URL_SCHEMES) or parsed.path.rstrip("/") != "/proxy":
        raise ViewerError(
            f"viewer URL {url!r} is not a Rerun gRPC address: use rerun+http://HOST:PORT/proxy "
            f"(e.g. rerun+http://{LOOPBACK}:{DEFAULT_VIEWER_PORT}/proxy)"
        )
    port = _url_port(url, parsed)
    if not _listening(parsed.hostname or LOOPBACK, port, timeout_s=1.0):
        raise ViewerError(
            f"no Rerun viewer listens at {url}: start one (`rerun --bind {LOOPBACK}`) or save "
            "a recording instead (--rerun-save FILE.rrd)"
        )
    return url


def _listening(host: str, port: int, timeout_s: float = 0.2) -> bool:
    try:
        with socket.create_connection((host, port), timeout=timeout_s):
            return True
    except OSError:
        return False


def _viewer_executable(target: ViewerTarget) -> str:
    if target.viewer_executable is not None:
        return target.viewer_executable
    beside = Path(sys.executable).with_name("rerun")
    if beside.exists():
        return str(beside)
    found = shutil.which("rerun")
    if found is None:
        raise ViewerError(
            "the Rerun viewer (`rerun`, from the rerun-sdk package) is not on PATH; "
            "save a recording instead (--rerun-save FILE.rrd) and open it elsewhere"
        )
    return found


def spawn_viewer(target: ViewerTarget) -> str:
    """Start a native viewer on ``target.bind``:``target.viewer_port`` (or reuse one already
    listening there) and return its gRPC URL. Raises ``ViewerError`` if it does not come up."""
    host = LOOPBACK if target.bind in ("0.0.0.0", "::") else target.bind
    url = f"rerun+http://{host}:{target.viewer_port}/proxy"
    if _listening(host, target.viewer_port):
        log.info("a Rerun viewer already listens on %s:%d: reusing it", host, target.viewer_port)
        return url
    command = [
        _viewer_executable(target),
        "--bind",
        target.bind,
        "--port",
        str(target.viewer_port),
        "--memory-limit",
        "75%",
    ]
    # The viewer's stderr goes to a file (a pipe nobody reads would fill and block it).
    with tempfile.TemporaryFile() as errors:
        try:
            process = subprocess.Popen(  # a fixed argument list, no shell
                command,
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=errors,
                start_new_session=True,
                env={**os.environ, "RERUN_APP_ONLY": "true"},
            )
        except OSError as err:
            raise ViewerError(
                f"cannot start the Rerun viewer {command[0]}: {err.strerror}"
            ) from err
        _wait_listening(process, host, target.viewer_port, errors)
    _SPAWNED.append(process)
    return url


def _wait_listening(
    process: subprocess.Popen[bytes], host: str, port: int, errors: IO[bytes]
) -> None:
    """Wait for a spawned viewer to listen; ``ViewerError`` if it exits or takes too long."""
    deadline = time.monotonic() + SPAWN_TIMEOUT_S
    while not _listening(host, port):
        code = process.poll()
        if code is not None:
            errors.seek(0)
            lines = errors.read().decode(errors="replace").strip().splitlines()
            raise ViewerError(
                f"the Rerun viewer exited at once (code {code}: "
                f"{lines[-1] if lines else 'no message'}); is there a display? "
                "save a recording instead (--rerun-save FILE.rrd)"
            )
        if time.monotonic() > deadline:
            process.terminate()
            process.wait(5.0)
            raise ViewerError(
                f"the Rerun viewer did not listen on {host}:{port} within {SPAWN_TIMEOUT_S:g} s"
            )
        time.sleep(0.05)
