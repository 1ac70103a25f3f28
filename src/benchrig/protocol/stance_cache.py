"""Stances found once per machine: the best-stance search (about a second a configuration) kept on
disk, so that planning a protocol again (``benchrig run`` after ``validate``, a rerun) starts the
bench at once.

A stance is a pure function of its inputs and of the model's code: the key hashes both (every
source file of ``benchrig.model``), so an edited model or another input never reads an old
result. Entries are pickles written atomically into a folder of this user's
(``$BENCHRIG_CACHE_DIR``, else ``$XDG_CACHE_HOME/benchrig``, else ``~/.cache/benchrig``); one that
cannot be read is computed again, and a folder that cannot be written leaves planning as it was.

A plan's stances not in the cache are searched on every core at once (``StancePrefetch``):
the planner names them before it walks the protocol, forked children search all but the
first while the planner itself reaches and searches the first. A child's stance is the same
pure function computed elsewhere; a child that fails leaves the search to the planner.
"""

from __future__ import annotations

import functools
import hashlib
import os
import pickle
import tempfile
from collections.abc import Callable
from pathlib import Path

from benchrig.forked import ForkedCall
from benchrig.model import Stance

#: Environment variable naming the cache folder; ``off`` turns the cache off.
CACHE_ENV = "BENCHRIG_CACHE_DIR"
_FORMAT = b"benchrig-stance-1"


def cache_dir() -> Path | None:
    """The folder stances are kept in (None: the cache is off)."""
    named = os.environ.get(CACHE_ENV)
    if named:
        return None if named == "off" else Path(named)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "benchrig"


@functools.cache
def _model_digest() -> bytes:
    """A digest of the model's code: a stance depends on it as much as on its inputs."""
    import benchrig.model

    digest = hashlib.sha256(_FORMAT)
    for path in sorted(Path(benchrig.model.__file__).parent.glob("*.py")):
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    return digest.digest()


def stance_key(inputs: tuple[object, ...]) -> str:
    """The file name of a stance: its inputs (as ``repr``) and the model's code, hashed."""
    digest = hashlib.sha256(_model_digest())
    digest.update(repr(inputs).encode())
    return digest.hexdigest()


def _path(folder: Path, inputs: tuple[object, ...]) -> Path:
    return folder / f"stance-{stance_key(inputs)}.pickle"


def _read(folder: Path | None, inputs: tuple[object, ...]) -> Stance | None:
    """The kept stance of ``inputs``, if there is one that reads."""
    if folder is None:
        return None
    try:
        found = pickle.loads(_path(folder, inputs).read_bytes())  # this user's own cache folder
    except (OSError, pickle.UnpicklingError, EOFError, AttributeError, ImportError, ValueError):
        return None
    return found if isinstance(found, Stance) else None


class StancePrefetch:
    """Stance searches started ahead, one forked child each (``benchrig.forked``)."""

    def __init__(self) -> None:
        self._calls: dict[str, ForkedCall[Stance]] = {}

    def start(self, inputs: tuple[object, ...], compute: Callable[[], Stance]) -> None:
        """Search the stance of ``inputs`` in a child unless it is kept or already searched
        (nothing happens where no child can be forked)."""
        key = stance_key(inputs)
        if key in self._calls or _read(cache_dir(), inputs) is not None:
            return
        call = ForkedCall.start(compute)
        if call is not None:
            call.submit()
            self._calls[key] = call

    def take(self, inputs: tuple[object, ...]) -> Stance | None:
        """The child's stance of ``inputs`` (waiting for it), or None if none was started or
        it failed."""
        call = self._calls.pop(stance_key(inputs), None)
        found = call.result() if call is not None else None
        return found if isinstance(found, Stance) else None

    def close(self) -> None:
        """Stop the searches not taken (a plan that ended early) and reap them."""
        for call in self._calls.values():
            call.close()
        self._calls.clear()


def cached_stance(
    inputs: tuple[object, ...],
    compute: Callable[[], Stance],
    prefetch: StancePrefetch | None = None,
) -> Stance:
    """The stance of ``inputs`` from the cache, or searched ahead by ``prefetch``, or
    ``compute()`` (then kept for next time)."""
    folder = cache_dir()
    kept = _read(folder, inputs)
    if kept is not None:
        return kept
    stance = (prefetch.take(inputs) if prefetch is not None else None) or compute()
    if folder is None:
        return stance
    path = _path(folder, inputs)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        _keep(path, pickle.dumps(stance, protocol=pickle.HIGHEST_PROTOCOL))
    except OSError:
        pass  # a read-only home: plan without keeping it
    return stance


def _keep(path: Path, data: bytes) -> None:
    """``data`` to ``path`` whole or not at all (a temporary file beside it, then a rename), so
    a planner running beside this one reads the old entry or the new one."""
    with tempfile.NamedTemporaryFile(dir=path.parent, prefix=".stance-", delete=False) as temp:
        temp.write(data)
    try:
        os.replace(temp.name, path)
    except OSError:
        os.unlink(temp.name)
        raise
