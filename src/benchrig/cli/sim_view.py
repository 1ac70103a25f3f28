"""`benchrig sim view`: the model in the Rerun viewer (registered on the `sim` group)."""

from __future__ import annotations

import typer


def register(sim_app: typer.Typer) -> None:
    """Add `sim view` to the `sim` group."""
