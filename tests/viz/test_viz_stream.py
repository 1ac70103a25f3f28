"""Outputs of a recording: targets from the CLI flags, loopback-only serving, streaming to a
running endpoint, a spawned viewer's arguments, and clear errors (no display in CI)."""

from __future__ import annotations

import os
import socket
import stat
import sys
import time

import psutil
import pytest

from benchrig.viz import RerunSink, ViewerError, ViewerTarget, open_recording, run_blueprint
from benchrig.viz import stream as stream_module
from benchrig.viz.stream import spawn_viewer


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def listening_addresses(port: int) -> set[str]:
    return {
        c.laddr.ip
        for c in psutil.Process(os.getpid()).net_connections(kind="inet")
        if c.status == psutil.CONN_LISTEN and c.laddr.port == port
    }


def test_cli_flags_make_a_target_and_none_means_no_sink(tmp_path):
    assert ViewerTarget.from_cli() is None
    target = ViewerTarget.from_cli(view=True, save=tmp_path / "a.rrd")
    assert target is not None and target.spawn and target.save == tmp_path / "a.rrd"
    assert target.bind == "127.0.0.1"
    assert "viewer on 127.0.0.1:9876" in target.describe()
    connect = ViewerTarget.from_cli(connect="rerun+http://127.0.0.1:9000/proxy")
    assert connect is not None and not connect.spawn and connect.connect.endswith("/proxy")


def test_a_served_endpoint_binds_loopback_only_and_stops_on_close():
    port = free_port()
    recording = open_recording(ViewerTarget(serve_port=port), run_blueprint())
    try:
        assert listening_addresses(port) == {"127.0.0.1"}
    finally:
        recording.close()
    deadline = time.monotonic() + 2.0
    while listening_addresses(port) and time.monotonic() < deadline:
        time.sleep(0.02)
    assert listening_addresses(port) == set()


def test_the_live_sink_streams_to_a_running_endpoint():
    port = free_port()
    server = open_recording(ViewerTarget(serve_port=port), run_blueprint())
    try:
        sink = RerunSink(ViewerTarget(connect=f"rerun+http://127.0.0.1:{port}/proxy"))
        for i in range(200):
            sink.write("/motor/A/state", {"current_a": 0.1, "joint_angle_rad": -1.0}, i + 1)
        started = time.perf_counter()
        sink.close()
        assert time.perf_counter() - started < 5.0
        assert sink.stats.translated == 200 and sink.stats.error is None
    finally:
        server.close()


@pytest.mark.parametrize(
    ("url", "message"),
    [
        ("http://127.0.0.1:9876/proxy", "not a Rerun gRPC address"),
        ("rerun+http://127.0.0.1:9876/", "not a Rerun gRPC address"),
        ("rerun+http://127.0.0.1:notaport/proxy", "bad port"),
    ],
)
def test_bad_viewer_urls_are_refused_before_anything_runs(url, message):
    with pytest.raises(ViewerError, match=message):
        RerunSink(ViewerTarget(connect=url))


def test_nothing_listening_at_the_url_is_refused_at_once():
    port = free_port()
    started = time.perf_counter()
    with pytest.raises(
        ViewerError, match=f"no Rerun viewer listens at rerun\\+http://127.0.0.1:{port}"
    ):
        RerunSink(ViewerTarget(connect=f"rerun+http://127.0.0.1:{port}/proxy"))
    assert time.perf_counter() - started < 3.0


def test_saving_onto_a_directory_is_refused(tmp_path):
    with pytest.raises(ViewerError, match="is a directory"):
        RerunSink(ViewerTarget(save=tmp_path))
    with pytest.raises(ViewerError, match="no Rerun output asked for"):
        open_recording(ViewerTarget(), run_blueprint())


def _fake_viewer(tmp_path, body: str):
    script = tmp_path / "fake-rerun"
    script.write_text(f"#!{sys.executable}\n{body}")
    script.chmod(script.stat().st_mode | stat.S_IEXEC)
    return str(script)


FAKE_LISTENER = """
import socket, sys, time
args = sys.argv[1:]
open(sys.argv[0] + ".args", "w").write(" ".join(args))
server = socket.socket()
server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
server.bind((args[args.index("--bind") + 1], int(args[args.index("--port") + 1])))
server.listen()
time.sleep(30)
"""


def test_a_spawned_viewer_is_told_to_bind_loopback(tmp_path):
    executable = _fake_viewer(tmp_path, FAKE_LISTENER)
    port = free_port()
    url = spawn_viewer(ViewerTarget(spawn=True, viewer_port=port, viewer_executable=executable))
    process = stream_module._SPAWNED.pop()
    try:
        assert url == f"rerun+http://127.0.0.1:{port}/proxy"
        args = (tmp_path / "fake-rerun.args").read_text().split()
        assert args[args.index("--bind") + 1] == "127.0.0.1"
        assert args[args.index("--port") + 1] == str(port)
        assert listening_addresses_of(process.pid, port) == {"127.0.0.1"}
    finally:
        process.terminate()
        process.wait(5)


def listening_addresses_of(pid: int, port: int) -> set[str]:
    deadline = time.monotonic() + 2.0
    while time.monotonic() < deadline:
        found = {
            c.laddr.ip
            for c in psutil.Process(pid).net_connections(kind="inet")
            if c.status == psutil.CONN_LISTEN and c.laddr.port == port
        }
        if found:
            return found
        time.sleep(0.02)
    return set()


def test_a_viewer_that_cannot_start_says_why(tmp_path):
    executable = _fake_viewer(
        tmp_path, "import sys\nsys.stderr.write('Error: no display found\\n')\nsys.exit(1)\n"
    )
    with pytest.raises(ViewerError, match=r"exited at once \(code 1: Error: no display found\)"):
        spawn_viewer(
            ViewerTarget(spawn=True, viewer_port=free_port(), viewer_executable=executable)
        )


def test_a_viewer_already_listening_is_reused(tmp_path):
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen()
        port = server.getsockname()[1]
        before = len(stream_module._SPAWNED)
        url = spawn_viewer(
            ViewerTarget(spawn=True, viewer_port=port, viewer_executable=str(tmp_path / "absent"))
        )
        assert url == f"rerun+http://127.0.0.1:{port}/proxy"
        assert len(stream_module._SPAWNED) == before


def test_a_missing_viewer_binary_is_a_clear_error(tmp_path):
    with pytest.raises(ViewerError, match="cannot start the Rerun viewer"):
        spawn_viewer(
            ViewerTarget(
                spawn=True,
                viewer_port=free_port(),
                viewer_executable=str(tmp_path / "no-such-rerun"),
            )
        )
