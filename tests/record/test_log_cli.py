"""`benchrig replay`, `benchrig export` and `benchrig log recover|info` on good and bad logs."""

from __future__ import annotations

import json

import pandas as pd
from mcap.reader import make_reader
from recordkit import Truth


def test_replay_json_tells_the_story(run_log: Truth, run_cli) -> None:
    result = run_cli("replay", str(run_log.path), "--json")
    assert result.exit_code == 0, result.stderr
    story = json.loads(result.stdout)
    assert story["run"]["outcome"] == "completed"
    assert story["run"]["rig"] == "simulated-bench"
    assert [s["label"] for s in story["steps"]] == ["ramp A"]
    assert story["problems"] == []
    counts = {c["topic"]: c["messages"] for c in story["channels"]}
    assert counts["/can/rx"] == len(run_log.can["/can/rx"])


def test_replay_prints_tables_for_humans(run_log: Truth, run_cli) -> None:
    result = run_cli("replay", str(run_log.path))
    assert result.exit_code == 0, result.stderr
    for text in ("simulated-bench", "completed", "/can/tx", "ramp A", "no problems found"):
        assert text in result.stdout


def test_a_corrupt_log_is_one_error_line_and_exit_2(tmp_path, run_cli) -> None:
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 64)
    for args in (
        ["replay", str(bad)],
        ["export", str(bad), "--to", "csv", str(tmp_path / "o")],
        ["log", "info", str(bad)],
        ["log", "recover", str(bad), str(tmp_path / "r.mcap")],
    ):
        result = run_cli(*args)
        assert result.exit_code == 2, args
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error:") and "bad.mcap" in lines[0]
        assert "Traceback" not in result.stderr


def test_export_writes_the_tables(run_log: Truth, tmp_path, run_cli) -> None:
    out = tmp_path / "tables"
    result = run_cli("export", str(run_log.path), "--to", "parquet", str(out), "--json")
    assert result.exit_code == 0, result.stderr
    manifest = json.loads(result.stdout)
    assert (out / "can.rx.parquet").exists()
    assert len(pd.read_parquet(out / "can.rx.parquet")) == len(run_log.can["/can/rx"])
    # The AK60 decoder is used when benchrig.devices has it, and the note says which it was.
    assert any("CAN frames" in note or "CAN decoder" in note for note in manifest["notes"])


def test_export_refuses_an_unknown_format(run_log: Truth, tmp_path, run_cli) -> None:
    result = run_cli("export", str(run_log.path), "--to", "xlsx", str(tmp_path))
    assert result.exit_code == 2
    assert "parquet or csv" in result.stderr


def test_log_recover_and_info(run_log: Truth, tmp_path, run_cli) -> None:
    cut = tmp_path / "cut.mcap"
    data = run_log.path.read_bytes()
    cut.write_bytes(data[: len(data) * 2 // 3])
    out = tmp_path / "fixed.mcap"
    result = run_cli("log", "recover", str(cut), str(out))
    assert result.exit_code == 0, result.stderr
    assert "cut short" in result.stdout
    with out.open("rb") as stream:
        assert make_reader(stream).get_summary() is not None
    again = run_cli("log", "recover", str(cut), str(out))
    assert again.exit_code == 2 and "exists already" in again.stderr
    info = run_cli("log", "info", str(cut), "--json")
    assert info.exit_code == 0
    assert json.loads(info.stdout)["integrity"]["truncated"] is True
    human = run_cli("log", "info", str(out))
    assert "finished" in human.stdout and "benchrig.recovery" in human.stdout
