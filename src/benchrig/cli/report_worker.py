"""The end-of-run report, made by a process started while the run goes on.

Loading the report's libraries (pandas, matplotlib) takes most of a second; made in the run's
own process after the last frame, that second comes between the motors stopping and the summary.
``benchrig run`` therefore starts this worker once it records: the worker loads them on the
other core (a process of its own: it takes no time from the control loop's interpreter), says
it is ready, and waits for the closed log's path; it then prints the verdicts and the report
line to the same standard output and exits with the report's code. The report is the same
``report_for_run`` the run would have made itself, so the files are byte-identical. A worker
not ready when the run ends is stopped and the run reports in its own process, as before.
"""

from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

#: Exit code of a worker whose log could not be reported (it printed why).
NO_REPORT = 4


@dataclass
class ReportWorker:
    """A started worker: its process and the pipe it says ``ready`` on."""

    process: subprocess.Popen[bytes]
    ready_fd: int

    @classmethod
    def start(cls) -> ReportWorker | None:
        """A worker printing to this process's own standard output, or None where output is
        captured (tests, ``--json``) or it cannot start."""
        from benchrig.cli.output import PipeSafeStream

        stream = sys.stdout
        if not isinstance(stream, PipeSafeStream) or stream.wrapped is not sys.__stdout__:
            return None
        return cls.spawn()

    @classmethod
    def spawn(cls, stdout: int | None = None) -> ReportWorker | None:
        """A worker writing to ``stdout`` (a file descriptor or ``subprocess.PIPE``; default
        this process's standard output), or None if it cannot start."""
        read_fd, write_fd = os.pipe()
        try:
            process = subprocess.Popen(
                [sys.executable, "-m", "benchrig.cli.report_worker", str(write_fd)],
                stdin=subprocess.PIPE,
                stdout=stdout,
                pass_fds=(write_fd,),
            )
        except OSError:
            os.close(read_fd)
            return None
        finally:
            os.close(write_fd)
        return cls(process, read_fd)

    is_ready: bool = False

    def ready(self, timeout_s: float = 0.0) -> bool:
        """It has loaded the report's libraries (waiting at most ``timeout_s`` for it)."""
        if not self.is_ready:
            found, _, _ = select.select([self.ready_fd], [], [], timeout_s)
            self.is_ready = bool(found) and os.read(self.ready_fd, 16).startswith(b"ready")
        return self.is_ready

    def report(self, log_path: Path, run_dir: Path) -> int | None:
        """The worker's report of the closed log (its exit code: 0 pass, 1 fail,
        ``NO_REPORT``), or None if it was not ready or failed (then it is stopped)."""
        sys.stdout.flush()
        code: int | None = None
        try:
            if self.ready() and self.process.stdin is not None:
                request = json.dumps({"log": str(log_path), "out": str(run_dir)})
                self.process.stdin.write(request.encode() + b"\n")
                self.process.stdin.close()
                code = self.process.wait()
        except OSError:
            code = None
        finally:
            self.stop()
        return code if code in (0, 1, NO_REPORT) else None

    def stop(self) -> None:
        """End the worker (if it still runs) and close its pipe."""
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait()
        if self.process.stdin is not None and not self.process.stdin.closed:
            self.process.stdin.close()
        os.close(self.ready_fd)


def _serve(ready_fd: int) -> int:
    # Ctrl-C at the terminal reaches the run, which ends safely and then asks for the report
    # or stops this worker: no traceback of this process on the way.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    from benchrig.cli.output import PipeSafeStream, console, err_console, route_library_logs
    from benchrig.cli.report_cmd import print_files, print_verdicts
    from benchrig.errors import LogError
    from benchrig.forked import core_free
    from benchrig.plots.canvas import load_matplotlib
    from benchrig.plots.jobs import DrawPool
    from benchrig.report import report_for_run

    route_library_logs()
    load_matplotlib()
    os.write(ready_fd, b"ready\n")
    os.close(ready_fd)
    line = sys.stdin.readline()
    if not line:
        return 0  # the run ended without a log to report, or reported it itself
    request = json.loads(line)
    sys.stdout = PipeSafeStream(sys.stdout)
    try:
        result = report_for_run(
            request["log"],
            request["out"],
            on_judged=lambda judged: print_verdicts(judged, out=console, run_notes=False),
            pool=DrawPool.start() if core_free() else None,  # matplotlib loaded: draws at once
        )
    except LogError as err:
        err_console.print(f"[bold red]no report:[/] {err}", soft_wrap=True)
        return NO_REPORT
    print_files(result, out=console)
    sys.stdout.flush()
    return result.exit_code


if __name__ == "__main__":
    code = _serve(int(sys.argv[1]))
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)  # the files are written and closed: no interpreter teardown to wait for
