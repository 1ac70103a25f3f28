"""The CLI as scripts use it: full values without a terminal, streams kept apart, --json,
a closed pipe, help in command-line words, one spelling per option, files with the umask's mode.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from benchrig.cli import command
from benchrig.cli.options import PRESET_NAMES
from benchrig.cli.output import plural
from benchrig.model import PRESET_ORDER

ROOT = Path(__file__).resolve().parents[2]
PASS_LOG = ROOT / "fixtures" / "logs" / "quick_pull_pass.mcap"
TRUNCATED_LOG = ROOT / "fixtures" / "logs" / "quick_pull_truncated.mcap"
ONE_PULL = ROOT / "fixtures" / "protocols" / "one_pull.yaml"
QUICK = ROOT / "fixtures" / "protocols" / "quick_pull.yaml"


def _tsv(text: str) -> list[list[str]]:
    return [line.split("\t") for line in text.splitlines() if "\t" in line]


@pytest.fixture
def umask_027():
    old = os.umask(0o027)
    try:
        yield 0o640
    finally:
        os.umask(old)


def _modes(folder: Path) -> dict[str, int]:
    return {
        str(p.relative_to(folder)): p.stat().st_mode & 0o777
        for p in folder.rglob("*")
        if p.is_file()
    }


# -- piped output --------------------------------------------------------------------------------


def test_piped_tables_are_tsv_with_full_values_and_no_ellipsis(run_cli, tmp_path):
    log = tmp_path / "frames.log"
    log.write_text(
        "(1700000000.123456) can0 00002968#0123456789ABCDEF\n"
        "(1700000000.223456) can0 00000868#0000007FFF7FF7FF\n"
    )
    table = run_cli("can", "decode", str(log))
    as_json = [
        json.loads(line)
        for line in run_cli("can", "decode", str(log), "--json").stdout.splitlines()
    ]
    assert table.exit_code == 0, table.stderr
    assert "…" not in table.stdout
    rows = _tsv(table.stdout)
    header, body = rows[0], [dict(zip(rows[0], row, strict=True)) for row in rows[1:]]
    assert {"time (s)", "kind", "motor", "position_rad", "error"} <= set(header)
    assert [row["kind"] for row in body] == ["reply", "command"]
    assert body[0]["error"] == as_json[0]["error_name"]  # a whole word, not 'com…'
    assert "2 frames" in table.stdout


def test_log_info_prints_the_sha256_whole(run_cli):
    result = run_cli("log", "info", str(PASS_LOG))
    digest = json.loads(run_cli("log", "info", str(PASS_LOG), "--json").stdout)["metadata"][
        "benchrig"
    ]["protocol_sha256"]
    assert len(digest) == 64
    assert f"protocol_sha256 = {digest}" in result.stdout
    assert "…" not in result.stdout


def test_validate_piped_prints_whole_lines(run_cli):
    result = run_cli("validate", str(ROOT / "protocols" / "pull_force.yaml"))
    assert result.exit_code == 0, result.stderr
    first = result.stdout.splitlines()[0]
    assert first.endswith("(<built-in sim-rig.yaml>)")  # the banner is one line, not wrapped
    assert "…" not in result.stdout
    assert any(row[0] == "baseline" and len(row) == 5 for row in _tsv(result.stdout))


def test_a_closed_pipe_is_not_a_failure(tmp_path):
    read_end, write_end = os.pipe()
    os.close(read_end)  # the reader is gone before the first line: every write is EPIPE
    try:
        done = subprocess.run(
            [
                sys.executable,
                "-m",
                "benchrig",
                "validate",
                str(ROOT / "protocols" / "pull_force.yaml"),
            ],
            stdout=write_end,
            stderr=subprocess.PIPE,
            text=True,
            timeout=120,
            check=False,
        )
    finally:
        os.close(write_end)
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr
    assert "BrokenPipe" not in done.stderr


# -- streams -------------------------------------------------------------------------------------


def test_nothing_is_printed_before_a_missing_file_is_reported(run_cli, tmp_path):
    result = run_cli("run", str(tmp_path / "nope.yaml"), "--out", str(tmp_path))
    assert result.exit_code == 2
    assert result.stdout == ""
    assert result.stderr.startswith("error: ") and "nope.yaml: file not found" in result.stderr


def test_warnings_go_to_stderr(run_cli):
    result = run_cli("log", "info", str(TRUNCATED_LOG))
    assert "warning:" in result.stderr
    assert "warning:" not in result.stdout


def test_an_abort_reason_is_printed_once(run_cli, tmp_path):
    result = run_cli(
        "run", str(ONE_PULL), "--out", str(tmp_path), "--sim-fault", "motor_silent=A@0.8"
    )
    assert result.exit_code == 3
    everything = result.stdout + result.stderr
    assert everything.count("stopped answering") == 1, everything
    assert "aborted: DeviceTimeout" in result.stdout
    assert re.search(r"^progress: .*step \d+/8", result.stderr, re.MULTILINE)  # no terminal: lines


# -- --json --------------------------------------------------------------------------------------


def test_run_json_is_the_only_stdout_and_holds_the_summary(cli_twin_run):
    assert cli_twin_run.exit_code == 0, cli_twin_run.stderr
    summary = cli_twin_run.summary  # parsed from the whole of stdout: nothing else is there
    assert summary["outcome"] == "completed"
    assert summary["steps_done"] == summary["steps_planned"] == 8
    assert summary["exit_code"] == 0 and summary["simulated"] is True
    assert summary["duration_s"] > 0 and summary["estimated_duration_s"] > 0
    report = summary["report"]
    assert report["outcome"] == "pass"
    assert report["report"] == json.loads(Path(report["files"]["json"]).read_text())
    assert cli_twin_run.log_path.is_file()
    assert "SIMULATED rig" in cli_twin_run.stderr and "progress:" in cli_twin_run.stderr
    # The report files follow the umask (0640 under umask 027), not 0600 or 0644.
    modes = _modes(Path(summary["run_dir"]))
    for name in ("report.html", "report.json", "report.md", "report.junit.xml"):
        assert modes[name] == 0o640, (name, oct(modes[name]))


def test_report_json_matches_the_files(run_cli, tmp_path):
    result = run_cli("report", str(PASS_LOG), "--out", str(tmp_path), "--json")
    summary = json.loads(result.stdout)
    assert result.exit_code == summary["exit_code"]
    assert summary["outcome"] == summary["report"]["outcome"]
    assert summary["report"] == json.loads((tmp_path / "report.json").read_text())
    assert set(summary["files"]) == {"html", "markdown", "json", "junit"}
    assert "report" in result.stderr  # the human summary moved to stderr


def test_sim_forces_json_states_the_colour_caps(run_cli, tmp_path, umask_027):
    plot = tmp_path / "maps.png"
    result = run_cli(
        "sim", "forces", "-c", "baseline", "--plot", str(plot), "--resolution-mm", "8", "--json"
    )
    assert result.exit_code == 0, result.stderr
    summary = json.loads(result.stdout)
    fx = summary["maps"]["max_fx_per_nm"]
    assert fx["capped"] is True and fx["colour_max"] < fx["max"]
    assert 0 < fx["above_cap_fraction"] < 0.1
    assert fx["min"] <= fx["colour_min"] <= fx["colour_max"]
    assert fx["at_pose"] > 0
    assert plot.stat().st_mode & 0o777 == umask_027


def test_sim_point_takes_units_and_shows_the_jacobian(run_cli):
    metres = json.loads(run_cli("sim", "point", "--x", "0.03", "--y", "-0.14", "--json").stdout)
    units = json.loads(run_cli("sim", "point", "--x", "3cm", "--y", "-140 mm", "--json").stdout)
    assert units == metres
    text = run_cli("sim", "point", "--x", "3cm", "--y", "-14cm").stdout
    j = metres["jacobian"]
    assert f"[{j[0][0]:+.4f}, {j[0][1]:+.4f}]" in text
    b = metres["elbows_m"]["B"]
    assert f"B_o ({b[0]:.4f}, {b[1]:.4f})" in text
    assert not re.search(r"\d\.\d{6,}", text)  # no full float precision
    bad = run_cli("sim", "point", "--x", "3 furlongs", "--y", "-0.14")
    assert bad.exit_code == 2 and "--x" in bad.stderr and "cm" in bad.stderr


# -- help and options ----------------------------------------------------------------------------


def _commands(cmd, path=()):
    yield path, cmd
    for name, sub in getattr(cmd, "commands", {}).items():
        yield from _commands(sub, (*path, name))


def test_help_speaks_command_line_not_python(run_cli, monkeypatch):
    monkeypatch.setenv("COLUMNS", "300")
    for path, _ in _commands(command()):
        result = run_cli(*path, "--help")
        assert result.exit_code == 0, path
        for leak in ("<bool>", "<list[str]>", "<str>", "<path>", "<int>", "<float>"):
            assert leak not in result.stdout, (path, leak)
        assert not re.search(r"\{[a-z_]+\}", result.stdout), path  # no lower-case {protocol}
    run_help = run_cli("run", "--help").stdout
    assert "{PROTOCOL}" in run_help
    assert all(name in run_cli("sim", "point", "--help").stdout for name in PRESET_NAMES)


def test_the_preset_names_of_the_help_are_the_models():
    assert PRESET_NAMES == PRESET_ORDER


def test_one_spelling_per_option_with_the_old_ones_hidden(run_cli, tmp_path):
    help_text = run_cli("replay", "--help").stdout + run_cli("sim", "view", "--help").stdout
    assert "--rerun-save" in help_text and "--rerun-connect" in help_text
    assert not re.search(r"(?<![-\w])--(save|connect|rerun)(?![-\w])", help_text)
    # Old spellings still parse (and keep their old rules).
    old = run_cli("replay", str(PASS_LOG), "--save", str(tmp_path / "x.rrd"))
    assert old.exit_code == 2 and "--save needs --rerun" in old.stderr
    out = tmp_path / "export"
    alias = run_cli("export", str(PASS_LOG), "--to", "csv", str(out), "--can-protocol", "mit-v3")
    assert alias.exit_code == 0, alias.stderr
    # -c is --config everywhere; can monitor's channel has no short option.
    monitor = run_cli("can", "monitor", "-c", "can0", "--duration", "0")
    assert monitor.exit_code == 2


def test_plural_forms():
    assert [plural(n, "row") for n in (0, 1, 2)] == ["0 rows", "1 row", "2 rows"]
    assert plural(1, "metadata record") == "1 metadata record"


# -- one overwrite rule, files with the umask's mode ---------------------------------------------


def test_export_and_recover_keep_existing_output_unless_forced(run_cli, tmp_path, umask_027):
    out = tmp_path / "tables"
    first = run_cli("export", str(PASS_LOG), "--to", "parquet", str(out))
    assert first.exit_code == 0, first.stderr
    again = run_cli("export", str(PASS_LOG), "--to", "parquet", str(out))
    assert again.exit_code == 2 and "--force" in again.stderr
    assert run_cli("export", str(PASS_LOG), "--to", "parquet", str(out), "--force").exit_code == 0
    modes = _modes(out)
    assert modes and set(modes.values()) == {umask_027}, modes  # tables, attachments, manifest
    copy = tmp_path / "copy.mcap"
    assert run_cli("log", "recover", str(TRUNCATED_LOG), str(copy)).exit_code == 0
    refused = run_cli("log", "recover", str(TRUNCATED_LOG), str(copy))
    assert refused.exit_code == 2 and "--force" in refused.stderr
    assert run_cli("log", "recover", str(TRUNCATED_LOG), str(copy), "--force").exit_code == 0
    assert copy.stat().st_mode & 0o777 == umask_027


def test_quick_pull_replay_folds_later_repeats(run_cli):
    folded = run_cli("replay", str(PASS_LOG))
    full = run_cli("replay", str(PASS_LOG), "--full")
    story = json.loads(run_cli("replay", str(PASS_LOG), "--json").stdout)

    def step_rows(text):
        rows = _tsv(text)
        start = next(i for i, row in enumerate(rows) if row[0] == "#" and "kind" in row)
        return [
            dict(zip(rows[start], row, strict=False))
            for row in rows[start + 1 :]
            if row[0].isdigit()
        ]

    all_rows, few_rows = step_rows(full.stdout), step_rows(folded.stdout)
    assert len(all_rows) == len(story["steps"])
    assert {row["repeat"] for row in all_rows} - {"-"} == {"1", "2"}
    assert {row["repeat"] for row in few_rows} - {"-"} == {"1"}
    hidden = len(all_rows) - len(few_rows)
    assert hidden > 0 and f"{hidden} steps of later repeats not shown" in folded.stdout


def test_library_warnings_reach_stderr_as_warning_lines(capsys):
    import logging

    from benchrig.cli.output import route_library_logs

    handler = route_library_logs()
    try:
        logging.getLogger("benchrig.devices.scale").warning("scale on %s: skipped %r", "pty", "x")
        logging.getLogger("benchrig.runner").info("not shown")
    finally:
        logging.getLogger("benchrig").removeHandler(handler)
    out = capsys.readouterr()
    assert out.out == ""
    assert out.err == "warning: scale on pty: skipped 'x'\n"
