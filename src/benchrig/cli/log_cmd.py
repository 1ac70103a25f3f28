"""Commands that read run logs: ``replay``, ``export``, and ``log recover`` / ``log info``.

They are thin: the work is in ``benchrig.record``, imported inside each command so that
``benchrig --help`` stays fast. An unreadable log raises ``LogError``: one line, exit code 2.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import typer
from rich.markup import escape
from rich.table import Table

from benchrig.cli import options
from benchrig.cli.output import console, plural, print_json, warn

_LOG_ARG = typer.Argument(..., help="The run log (.mcap).", show_default=False, metavar="LOG")


def _fmt(value: Any, digits: int = 3) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return str(value)


def _summary_table(story: dict[str, Any]) -> Table:
    run = story["run"]
    summary = Table.grid(padding=(0, 2))
    summary.add_column(style="bold")
    summary.add_column()
    outcome = run["outcome"] or ("never ended" if not run["ended"] else "-")
    rows = [
        ("log", story["log"]),
        ("protocol", run["protocol"]),
        ("rig", run["rig"]),
        ("simulated", run["simulated"]),
        ("outcome", outcome),
        ("reason", run["reason"]),
        ("started", story["start_time"]),
        ("duration", f"{story['duration_s']:.3f} s"),
        ("messages", story["messages"]),
    ]
    for key, value in rows:
        summary.add_row(key, escape(_fmt(value)))
    return summary


def _channels_table(story: dict[str, Any]) -> Table:
    channels = Table(title="channels", title_justify="left")
    for name, justify in (
        ("topic", "left"),
        ("messages", "right"),
        ("rate Hz", "right"),
        ("first s", "right"),
        ("last s", "right"),
    ):
        channels.add_column(name, justify=justify)  # type: ignore[arg-type]
    for channel in story["channels"]:
        channels.add_row(
            escape(channel["topic"]),
            str(channel["messages"]),
            _fmt(channel["rate_hz"], 1),
            _fmt(channel["first_s"]),
            _fmt(channel["last_s"]),
        )
    return channels


def _ok_text(ok: bool | None) -> str:
    return "[green]yes[/]" if ok else ("[red]no[/]" if ok is False else "-")


def _foldable(steps: list[dict[str, Any]]) -> list[bool]:
    """Which steps a compact table leaves out: those of a later repeat that went well, in a
    configuration whose first repeat is shown."""
    first = {s["configuration"] for s in steps if s["repeat"] == 1}
    return [
        s["repeat"] is not None
        and s["repeat"] > 1
        and s["ok"] is True
        and s["configuration"] in first
        for s in steps
    ]


def _steps_table(story: dict[str, Any], full: bool) -> Table:
    """One row per step; without ``full`` the later repeats' steps that went well are folded
    (as ``benchrig validate`` folds them), every failed or unfinished step is shown."""
    steps = Table(title="steps", title_justify="left")
    for name in ("#", "kind", "label", "configuration", "repeat", "start s", "duration s", "ok"):
        steps.add_column(name)
    folded = 0
    for step, foldable in zip(story["steps"], _foldable(story["steps"]), strict=True):
        if foldable and not full:
            folded += 1
            continue
        steps.add_row(
            _fmt(step["index"]),
            escape(_fmt(step["kind"])),
            escape(_fmt(step["label"])),
            escape(_fmt(step["configuration"])),
            _fmt(step["repeat"]),
            _fmt(step["start_s"]),
            _fmt(step["duration_s"]),
            _ok_text(step["ok"]),
        )
    if folded:
        steps.caption = (
            f"{plural(folded, 'step')} of later repeats not shown (all ok, as in repeat 1); "
            "--full lists every step"
        )
    return steps


def _print_story(story: dict[str, Any], full: bool) -> None:
    """The replay story as rich tables, for humans."""
    console.print(_summary_table(story))
    console.print(_channels_table(story))
    if story["steps"]:
        console.print(_steps_table(story, full))
    if story["problems"]:
        console.print(f"[bold]{plural(len(story['problems']), 'problem')}[/]")
        for problem in story["problems"]:
            console.print(f"  [yellow]{escape(problem['kind'])}[/]: {escape(problem['message'])}")
    else:
        console.print("[green]no problems found[/]")


def replay(
    log: Path = _LOG_ARG,
    as_json: bool = typer.Option(False, "--json", help="Print the story as JSON."),
    full: bool = typer.Option(False, "--full", help="List every step, repeats included."),
    view: bool = typer.Option(
        False, "--view", help="Rebuild the Rerun views from the log in a new viewer."
    ),
    rerun_save: Path | None = options.rerun_save("Rebuild the Rerun views into FILE.rrd."),
    rerun_connect: str | None = options.rerun_connect(
        "Rebuild the Rerun views and stream them to a running viewer at URL."
    ),
    old_rerun: bool = options.hidden("--rerun", False),
    old_save: Path | None = options.hidden("--save"),
) -> None:
    """Tell the story of a run from its log: what ran, how it ended, what went wrong."""
    from benchrig.record import describe, open_log

    save = options.one_of(rerun_save, old_save, "--rerun-save", "--save")
    if old_save is not None and not old_rerun:
        from benchrig.errors import InputError

        raise InputError("--save needs --rerun (or write --rerun-save FILE.rrd)")
    spawn = view or (old_rerun and save is None and rerun_connect is None)
    opened = open_log(log)
    story = describe(opened)
    if as_json:
        print_json(story)
    else:
        _print_story(story, full)
    if spawn or save is not None or rerun_connect is not None:
        from benchrig.viz import rebuild_from_log

        rebuild_from_log(opened, save=save, spawn=spawn, connect=rerun_connect)
        if save is not None and not as_json:
            console.print(f"Rerun recording written to {save}")


_FRAME_IDENTITY = ("timestamp", "arbitration_id", "is_extended_id", "dlc", "data_hex")


def _rig_of_log(log: Any) -> Any:
    """The rig file the log was recorded with (its ``rig.yaml`` attachment), if it loads."""
    from benchrig.errors import BenchrigError
    from benchrig.protocol import load_rig

    attachment = log.attachments.get("rig.yaml")
    if attachment is None:
        return None
    try:
        return load_rig(Path(f"{log.path} (rig.yaml)"), raw=attachment.data)
    except BenchrigError as err:
        warn(f"the log's rig.yaml does not load ({err}): CAN frames decoded with the table ranges")
        return None


def can_decoder(protocol: str | None, rig: Any = None) -> tuple[Callable[[Any], Any], str]:
    """A decoder of the log's CAN frames (each motor with the ranges of ``rig``), and a note."""
    import can

    from benchrig.cli.can_cmd import motor_codecs

    chosen, codecs = motor_codecs(protocol, rig, [])

    def decode_can(frame: Any) -> dict[str, Any]:
        msg = can.Message(
            arbitration_id=frame.arbitration_id,
            is_extended_id=frame.is_extended_id,
            dlc=frame.dlc,
            data=frame.data,
            is_error_frame=frame.is_error_frame,
            is_remote_frame=frame.is_remote_frame,
            timestamp=frame.timestamp,
        )
        fields = codecs.decode(msg).as_dict()
        return {k: v for k, v in fields.items() if k not in _FRAME_IDENTITY}

    ranges = "the rig file's ranges" if rig is not None else "the table's ranges"
    return decode_can, f"CAN frames decoded as {chosen} with {ranges} (benchrig.devices)"


def export_cmd(
    log: Path = _LOG_ARG,
    to: str = typer.Option(
        ..., "--to", help="Table format: parquet or csv.", show_default=False, metavar="parquet|csv"
    ),
    out_dir: Path = typer.Argument(
        ..., help="Folder for the tables.", show_default=False, metavar="DIR"
    ),
    can_protocol: str | None = options.can_protocol(
        None, options.CAN_PROTOCOL_HELP + " Default: as the log's rig.yaml says."
    ),
    old_can_protocol: str | None = options.hidden("--can-protocol"),
    force: bool = typer.Option(False, "--force", help="Overwrite DIR if it holds files."),
    as_json: bool = typer.Option(False, "--json", help="Print the manifest as JSON."),
) -> None:
    """Write one table per channel (Parquet or CSV), the attachments and a manifest."""
    from benchrig.errors import InputError
    from benchrig.record import export, open_log

    if to not in ("parquet", "csv"):
        raise InputError(f"--to must be parquet or csv, got {to!r}")
    chosen = options.one_of(can_protocol, old_can_protocol, "--protocol", "--can-protocol")
    opened = open_log(log)
    decoder, note = can_decoder(chosen, _rig_of_log(opened))
    manifest = export(opened, to, out_dir, decode_can=decoder, overwrite=force)  # type: ignore[arg-type]
    manifest["notes"] = [note, *[n for n in manifest["notes"] if "decoder" not in n]]
    if as_json:
        print_json(manifest)
        return
    _print_manifest(manifest, out_dir, opened.integrity.describe())


def _print_manifest(manifest: dict[str, Any], out_dir: Path, warnings: list[str]) -> None:
    """What an export wrote: rows and files of each table, the attachments, notes, warnings."""
    for table in manifest["tables"]:
        console.print(f"{plural(table['rows'], 'row'):>14}  {escape(str(out_dir / table['file']))}")
    for attachment in manifest["attachments"]:
        console.print(f"{'attachment':>14}  {escape(str(out_dir / attachment['file']))}")
    for line in manifest["notes"]:
        console.print(f"note: {escape(line)}")
    for line in warnings:
        warn(line)


def recover_cmd(
    log: Path = _LOG_ARG,
    out: Path = typer.Argument(
        ..., help="Where to write the finished copy.", show_default=False, metavar="OUT"
    ),
    force: bool = typer.Option(False, "--force", help="Overwrite OUT if it exists."),
    as_json: bool = typer.Option(False, "--json", help="Print the report as JSON."),
) -> None:
    """Write a finished copy (summary and index) of a log that was cut short or damaged;
    an existing OUT is kept unless --force (as `export` keeps a folder with files)."""
    from benchrig.record import recover

    report = recover(log, out, overwrite=force)
    if as_json:
        print_json(report.to_dict())
        return
    console.print(
        f"wrote {escape(report.out)}: {plural(report.messages, 'message')} on "
        f"{plural(report.channels, 'channel')}, {plural(report.attachments, 'attachment')}, "
        f"{plural(report.metadata_records, 'metadata record')}"
    )
    if report.lossless:
        console.print("the source was complete: nothing was lost")
    else:
        if not report.source_finished:
            console.print(
                f"the source was cut short: {report.unreadable_bytes} bytes at its end were "
                "unreadable, and whatever its writer had not flushed is lost"
            )
        if report.damaged_chunks:
            console.print(f"{plural(report.damaged_chunks, 'damaged chunk')} skipped")
        for problem in report.problems:
            console.print(f"  {escape(problem)}")


def info_cmd(
    log: Path = _LOG_ARG,
    as_json: bool = typer.Option(False, "--json", help="Print as JSON."),
) -> None:
    """Integrity, channels, metadata and attachments of a log, without decoding messages."""
    from rich.markup import escape

    from benchrig.record import open_log

    opened = open_log(log)
    info: dict[str, Any] = {
        "log": str(opened.path),
        "library": opened.library,
        "integrity": opened.integrity.to_dict(),
        "channels": {
            topic: {
                "schema": channel.schema_name,
                "messages": channel.message_count,
                "rate_hz": channel.rate_hz,
            }
            for topic, channel in opened.channels.items()
        },
        "metadata": opened.metadata,
        "attachments": {
            name: {"media_type": a.media_type, "bytes": len(a.data)}
            for name, a in opened.attachments.items()
        },
    }
    if as_json:
        print_json(info)
        return
    state = "finished" if opened.integrity.finished else "cut short"
    console.print(
        f"{escape(str(opened.path))}: {state}, {plural(opened.message_count, 'message')}, "
        f"{opened.duration_s:.3f} s, written by {escape(opened.library)}"
    )
    for line in opened.integrity.describe():
        warn(line)
    for topic, channel in info["channels"].items():
        console.print(
            f"  {escape(topic)}: {plural(channel['messages'], 'message')} "
            f"({escape(channel['schema'])})"
        )
    for name, record in opened.metadata.items():
        _print_mapping(f"metadata {name}", record)
    for name, attachment in info["attachments"].items():
        console.print(
            f"  attachment {escape(name)}: {plural(attachment['bytes'], 'byte')}, "
            f"{escape(attachment['media_type'])}"
        )


def _print_mapping(title: str, mapping: Mapping[str, str]) -> None:
    from rich.markup import escape

    console.print(f"  {escape(title)}")
    for key, value in mapping.items():
        console.print(f"    {escape(key)} = {escape(value)}")


def register(app: typer.Typer) -> None:
    """Add ``replay``, ``export`` and the ``log`` group to the root app."""
    app.command("replay")(replay)
    app.command("export")(export_cmd)
    log_app = typer.Typer(
        name="log",
        help="Inspect and repair run logs (MCAP).",
        no_args_is_help=True,
        context_settings={"help_option_names": ["-h", "--help"]},
    )
    log_app.command("recover")(recover_cmd)
    log_app.command("info")(info_cmd)
    app.add_typer(log_app, name="log")
