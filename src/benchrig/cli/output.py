"""Printing helpers shared by the commands: one console, one error format."""

from __future__ import annotations

import json
import sys
from typing import Any, NoReturn

from rich.console import Console
from rich.markup import escape

console = Console(highlight=False)
err_console = Console(stderr=True, highlight=False)


def fail(message: str, exit_code: int = 2) -> NoReturn:
    """Print one clear error line (more lines if the error lists several problems) and exit."""
    err_console.print(f"[bold red]error:[/] {escape(message)}", markup=True, soft_wrap=True)
    sys.exit(exit_code)


def print_json(payload: Any) -> None:
    """Machine-readable output on stdout, nothing else on the line."""
    sys.stdout.write(json.dumps(payload, indent=2, allow_nan=False) + "\n")
    sys.stdout.flush()
