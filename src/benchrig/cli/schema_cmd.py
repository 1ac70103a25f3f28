"""`benchrig schema protocol|rig`: the JSON Schema of the files as people write them.

Point an editor at it (the shipped files carry ``# yaml-language-server: $schema=...``) and it
completes keys, shows units and descriptions, and flags a typo'd key as the loader would.
"""

from __future__ import annotations

import json
from pathlib import Path

import typer

from benchrig.cli.output import console
from benchrig.errors import InputError

KINDS = ("protocol", "rig")


def register(app: typer.Typer) -> None:
    """Add `schema` to the root app."""
    app.command("schema")(schema_cmd)


def schema_text(kind: str) -> str:
    """The schema of ``kind`` as the shipped ``schemas/<kind>.schema.json`` holds it."""
    from benchrig.protocol.file_schema import file_schema

    if kind not in KINDS:
        raise InputError(f"schema of {kind!r}: there are schemas of {' and '.join(KINDS)}")
    return json.dumps(file_schema(kind), indent=2, ensure_ascii=False) + "\n"  # type: ignore[arg-type]


def schema_cmd(
    kind: str = typer.Argument(..., help="protocol or rig.", metavar="protocol|rig"),
    out: Path | None = typer.Option(
        None, "--out", "-o", help="Write the schema to FILE instead of stdout.", metavar="FILE"
    ),
) -> None:
    """Print the JSON Schema of protocol or rig files (for editors: completion, units, typos)."""
    text = schema_text(kind)
    if out is None:
        typer.echo(text, nl=False)
        return
    from benchrig.files import write_atomic

    write_atomic(out, text.encode("utf-8"))
    console.print(f"wrote {out}")
