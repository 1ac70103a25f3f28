"""Options that several commands share, spelled one way everywhere.

Rerun outputs are ``--view`` (spawn a viewer), ``--rerun-save FILE.rrd`` and ``--rerun-connect
URL`` on every command that draws; the motors' CAN protocol is ``--protocol/-p
mit-v3|mit-legacy`` on every command that decodes frames; ``-c`` is always ``--config``. Older
spellings (``--save``, ``--connect``, ``--rerun``, ``--can-protocol``) still work, hidden.
"""

from __future__ import annotations

from typing import Any, TypeVar

import typer

from benchrig.errors import InputError

T = TypeVar("T")

#: The paper's nine presets (``benchrig.model.PRESET_ORDER``, written out so that ``--help``
#: does not import NumPy; a test holds the two equal).
PRESET_NAMES = (
    "baseline",
    "retracted-AD",
    "elongated-AD",
    "retracted-BC",
    "elongated-BC",
    "retracted-E",
    "elongated-E",
    "retracted-N",
    "elongated-N",
)
CONFIG_HELP = f"A preset of the paper: {', '.join(PRESET_NAMES)}."

CAN_PROTOCOL_METAVAR = "mit-v3|mit-legacy"
CAN_PROTOCOL_HELP = "CAN protocol of the motors: mit-v3 (AK60-6 V3.0) or mit-legacy (V1/V2)."


def rerun_save(help_text: str) -> Any:
    """``--rerun-save FILE``."""
    return typer.Option(None, "--rerun-save", help=help_text, metavar="FILE")


def rerun_connect(help_text: str) -> Any:
    """``--rerun-connect URL``."""
    return typer.Option(None, "--rerun-connect", help=help_text, metavar="URL")


def hidden(name: str, default: Any = None) -> Any:
    """An old spelling kept working, not shown in the help."""
    return typer.Option(default, name, hidden=True)


def can_protocol(default: str | None, help_text: str = CAN_PROTOCOL_HELP) -> Any:
    """``--protocol/-p mit-v3|mit-legacy``."""
    return typer.Option(default, "--protocol", "-p", help=help_text, metavar=CAN_PROTOCOL_METAVAR)


def one_of(new: T | None, old: T | None, new_flag: str, old_flag: str) -> T | None:
    """The value given under the new or the old spelling (both: they must agree)."""
    if new is not None and old is not None and new != old:
        raise InputError(f"{old_flag} is the old spelling of {new_flag}: give one of them")
    return new if new is not None else old
