"""`benchrig schema protocol|rig`: JSON Schema of the files as people write them (placeholder)."""

from __future__ import annotations

import typer


def register(app: typer.Typer) -> None:
    """Add `schema` to the root app."""
