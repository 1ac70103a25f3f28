"""Stances kept on disk: the same inputs read back the very stance, other inputs or a damaged
entry compute it again, and the key follows the model's code."""

from __future__ import annotations

import dataclasses
import os
import pickle
from pathlib import Path

import numpy as np
import pytest

from benchrig.forked import can_fork
from benchrig.model import LinkLengths, best_stance
from benchrig.protocol import load_protocol, load_rig, stance_cache
from benchrig.protocol.planner import Planner

ROOT = Path(__file__).resolve().parents[2]
LENGTHS = LinkLengths(A=0.1, B=0.2, C=0.2, D=0.1, E=0.05, N=0.1)


@pytest.fixture
def folder(tmp_path, monkeypatch):
    monkeypatch.setenv(stance_cache.CACHE_ENV, str(tmp_path))
    return tmp_path


def _same(a, b) -> bool:
    """Field by field, arrays by value (a stance holds leg states of numpy arrays)."""
    if dataclasses.is_dataclass(a) and not isinstance(a, type):
        return type(a) is type(b) and all(
            _same(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a)
        )
    if isinstance(a, np.ndarray | np.generic):
        return bool(np.array_equal(a, b, equal_nan=True))
    return a == b or (a != a and b != b)  # NaN equals NaN here


def _counted(calls, stride, resolution_m=0.004):
    def compute():
        calls.append(stride)
        return best_stance(LENGTHS, stride, resolution_m, kappa_max=6.0)

    return compute


def test_the_same_inputs_read_the_stance_back_without_searching(folder):
    calls = []
    first = stance_cache.cached_stance((LENGTHS, 0.06), _counted(calls, 0.06))
    again = stance_cache.cached_stance((LENGTHS, 0.06), _counted(calls, 0.06))
    assert calls == [0.06]
    assert _same(again, first) and not _same(again, dataclasses.replace(first, y_m=0.0))
    other = stance_cache.cached_stance((LENGTHS, 0.04), _counted(calls, 0.04))
    assert calls == [0.06, 0.04] and other.stride_m == pytest.approx(0.04, abs=0.005)
    assert len(list(folder.glob("stance-*.pickle"))) == 2


def test_a_damaged_entry_is_computed_again(folder):
    calls = []
    stance_cache.cached_stance((LENGTHS, 0.06), _counted(calls, 0.06))
    (entry,) = folder.glob("stance-*.pickle")
    entry.write_bytes(b"not a pickle")
    found = stance_cache.cached_stance((LENGTHS, 0.06), _counted(calls, 0.06))
    assert calls == [0.06, 0.06]
    assert _same(pickle.loads(entry.read_bytes()), found)


def test_off_computes_every_time(monkeypatch, tmp_path):
    monkeypatch.setenv(stance_cache.CACHE_ENV, "off")
    calls = []
    stance_cache.cached_stance((LENGTHS, 0.06), _counted(calls, 0.06))
    stance_cache.cached_stance((LENGTHS, 0.06), _counted(calls, 0.06))
    assert calls == [0.06, 0.06] and stance_cache.cache_dir() is None


def test_the_key_depends_on_the_inputs_and_the_model_code(monkeypatch):
    key = stance_cache.stance_key((LENGTHS, 0.06))
    assert key != stance_cache.stance_key((LENGTHS, 0.0600001))
    monkeypatch.setattr(stance_cache, "_model_digest", lambda: b"another model")
    assert stance_cache.stance_key((LENGTHS, 0.06)) != key


def _forks() -> None:
    if not can_fork():
        pytest.skip("no fork here (one core, or threads in this process)")


def test_a_stance_searched_ahead_in_a_child_is_the_stance_searched_here(monkeypatch):
    monkeypatch.setenv(stance_cache.CACHE_ENV, "off")  # nothing read from disk
    _forks()
    ahead = stance_cache.StancePrefetch()
    calls: list[float] = []
    ahead.start((LENGTHS, 0.06), _counted(calls, 0.06, 0.01))
    found = stance_cache.cached_stance((LENGTHS, 0.06), _counted(calls, 0.06, 0.01), ahead)
    assert calls == []  # searched by the child only
    assert _same(found, best_stance(LENGTHS, 0.06, 0.01, kappa_max=6.0))
    assert ahead.take((LENGTHS, 0.06)) is None  # taken once


def test_a_child_that_fails_leaves_the_search_to_the_planner(folder):
    _forks()
    parent = os.getpid()
    calls: list[float] = []

    def only_here():
        if os.getpid() != parent:
            raise RuntimeError("the child fails")
        return _counted(calls, 0.06, 0.01)()

    ahead = stance_cache.StancePrefetch()
    ahead.start((LENGTHS, 0.06), only_here)
    found = stance_cache.cached_stance((LENGTHS, 0.06), only_here, ahead)
    assert calls == [0.06] and found.stride_m == pytest.approx(0.06, abs=0.005)
    ahead.start((LENGTHS, 0.06), only_here)  # kept on disk now: no child
    assert ahead.take((LENGTHS, 0.06)) is None


def test_the_planner_searches_ahead_the_stances_its_walk_asks_for():
    protocol = load_protocol(ROOT / "fixtures" / "protocols" / "quick_pull.yaml")
    planner = Planner(protocol, load_rig(None))
    requests = planner._stance_requests()
    planner.plan()
    assert len(requests) == 2 and list(planner.predictor._stances) == [
        (lengths, target, mode, ceiling, clearance)
        for target, lengths, mode, ceiling, clearance in requests
    ]
