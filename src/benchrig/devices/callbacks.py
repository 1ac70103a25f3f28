"""Calling the hooks a device was given (the log, a live view) without letting them hurt it.

A recorder that raises, a view that hangs up: the motor must still be commanded, the frame
still counts as sent, the safe state still goes out. Their exceptions are logged, not raised.
"""

from __future__ import annotations

import logging
from collections.abc import Callable

log = logging.getLogger(__name__)


def call_quietly(callback: Callable[..., object] | None, *args: object, what: str) -> bool:
    """Call ``callback(*args)`` if there is one; False (and the traceback logged, naming
    ``what``) if it raised, never the exception."""
    if callback is None:
        return True
    try:
        callback(*args)
    except Exception:
        log.exception("%s failed", what)
        return False
    return True
