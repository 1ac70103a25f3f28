"""Damaged and cut logs: a clear ``LogError``, or exactly what the intact part holds; no hang.

The expectations come from the stock ``mcap`` library: which messages each chunk holds, and
where each chunk, metadata record and attachment ends in the file.
"""

from __future__ import annotations

import contextlib
import io
from collections import Counter
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.data_stream import ReadDataStream
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import breakup_chunk
from recordkit import ATTACHMENTS, METADATA, frame, state

from benchrig.errors import LogError
from benchrig.record import Recorder, describe, open_log, recover

FUZZ = settings(
    max_examples=150,
    deadline=2000,  # ms: a hang or a pathological slow path fails the example
    suppress_health_check=[HealthCheck.function_scoped_fixture],
    derandomize=True,
    database=None,
)


def _small_log(path: Path) -> bytes:
    """A small finished log with many chunks (tiny chunk size), metadata and attachments."""
    rec = Recorder(path, chunk_size=1500)
    rec.start(METADATA, ATTACHMENTS[:2])
    for i in range(240):
        rec.write_can(frame(i), "rx" if i % 2 else "tx", "can0", log_time_ns=1_000 + i)
        if i % 8 == 0:
            rec.write("/motor/A/state", state(i, 104), log_time_ns=1_000 + i)
    rec.close("completed", "done")
    return path.read_bytes()


@pytest.fixture(scope="module")
def small(tmp_path_factory: pytest.TempPathFactory) -> bytes:
    return _small_log(tmp_path_factory.mktemp("small") / "small.mcap")


def _chunks(data: bytes) -> list[tuple[int, Counter[tuple[str, int]]]]:
    """(end offset, messages) of every chunk, read with the stock library."""
    reader = make_reader(io.BytesIO(data))
    summary = reader.get_summary()
    assert summary is not None
    found = []
    for index in summary.chunk_indexes:
        stream = io.BytesIO(data)
        stream.seek(index.chunk_start_offset + 9)
        chunk = Chunk.read(ReadDataStream(stream))
        messages = Counter(
            (summary.channels[record.channel_id].topic, record.sequence)
            for record in breakup_chunk(chunk)
            if isinstance(record, Message)
        )
        found.append((index.chunk_start_offset + index.chunk_length, messages))
    return found


def _read(data: bytes, tmp_path: Path, **options: bool):
    path = tmp_path / "damaged.mcap"
    path.write_bytes(data)
    return open_log(path, **options)


def _messages(log) -> Counter[tuple[str, int]]:
    return Counter(
        (topic, seq) for topic in log.topics for seq in log.tables[topic]["sequence"].tolist()
    )


def test_the_small_log_has_many_chunks(small: bytes) -> None:
    assert len(_chunks(small)) >= 10


@pytest.mark.parametrize(
    ("data", "message"),
    [
        (b"", "empty file"),
        (b"\x89MCA", "cut inside the MCAP magic"),
        (b"PK\x03\x04 this is a zip file, not a log", "not an MCAP file"),
        (b"\x89MCAP0\r\n", "ends before its MCAP Header"),
        (b"\x89MCAP0\r\n\xee" + bytes(40), "unknown record opcode 0xee"),
        (b"\x89MCAP0\r\n\x03" + (4).to_bytes(8, "little") + bytes(4), "not an MCAP Header"),
    ],
)
def test_not_a_log_is_one_clear_error(tmp_path, data: bytes, message: str) -> None:
    with pytest.raises(LogError, match=message):
        _read(data, tmp_path)


@FUZZ
@given(position=st.integers(min_value=0), mask=st.integers(min_value=1, max_value=255))
def test_any_flipped_byte_in_a_finished_log_is_refused(small, tmp_path, position, mask) -> None:
    damaged = bytearray(small)
    damaged[position % len(small)] ^= mask
    with pytest.raises(LogError, match="not a readable MCAP log"):
        _read(bytes(damaged), tmp_path)


@FUZZ
@given(cut=st.integers(min_value=0))
def test_a_cut_log_holds_exactly_its_complete_chunks(small, tmp_path, cut) -> None:
    cut %= len(small) + 1
    header_end = 8 + 9 + int.from_bytes(small[9:17], "little")
    if cut < header_end:
        with pytest.raises(LogError):
            _read(small[:cut], tmp_path)
        return
    log = _read(small[:cut], tmp_path)
    expected: Counter[tuple[str, int]] = Counter()
    for end, messages in _chunks(small):
        if end <= cut:
            expected.update(messages)
    assert _messages(log) == expected
    assert log.integrity.truncated == (cut < len(small))
    assert log.integrity.readable_bytes <= cut
    # Metadata and attachments written before the cut are all there, byte for byte.
    reader = make_reader(io.BytesIO(small))
    summary = reader.get_summary()
    assert summary is not None
    names = {i.name for i in summary.metadata_indexes if i.offset + i.length <= cut}
    assert names <= set(log.metadata)
    for index in summary.attachment_indexes:
        if index.offset + index.length <= cut:
            assert log.attachments[index.name].data == {n: d for n, _, d in ATTACHMENTS}[index.name]
    describe(log)  # the story of any cut log can be told


@pytest.mark.parametrize("chunk", [0, 3, -1])
def test_cuts_at_the_edges_of_a_chunk(small, tmp_path, chunk: int) -> None:
    chunks = _chunks(small)
    end, _ = chunks[chunk]
    for cut in (end - 1, end, end + 1):
        log = _read(small[:cut], tmp_path)
        expected = sum((m for e, m in chunks if e <= cut), Counter())
        assert _messages(log) == expected


@FUZZ
@given(
    cut=st.integers(min_value=0),
    flips=st.lists(st.tuples(st.integers(min_value=0), st.integers(1, 255)), max_size=4),
    salvage=st.booleans(),
)
def test_damage_anywhere_gives_a_log_or_a_log_error(small, tmp_path, cut, flips, salvage) -> None:
    data = bytearray(small[: cut % (len(small) + 1)])
    for position, mask in flips:
        if data:
            data[position % len(data)] ^= mask
    try:
        log = _read(bytes(data), tmp_path, salvage=salvage)
    except LogError:
        return
    try:
        describe(log)
        for topic in log.topics:
            log.tables[topic]
    except LogError:
        pass


@FUZZ
@given(payload=st.binary(max_size=400))
def test_random_bytes_after_the_magic_are_refused_or_salvaged(tmp_path, payload) -> None:
    data = b"\x89MCAP0\r\n" + payload
    with pytest.raises(LogError):
        _read(data, tmp_path)
    with contextlib.suppress(LogError):
        _read(data, tmp_path, salvage=True)


def _middle_chunk_damaged(small: bytes) -> tuple[bytes, Counter[tuple[str, int]]]:
    chunks = _chunks(small)
    end, lost = chunks[len(chunks) // 2]
    damaged = bytearray(small)
    damaged[end - 5] ^= 0x55  # inside the compressed records of that chunk
    return bytes(damaged), lost


def test_a_damaged_chunk_is_refused_then_salvaged(small, tmp_path) -> None:
    damaged, lost = _middle_chunk_damaged(small)
    with pytest.raises(LogError, match="benchrig log recover"):
        _read(damaged, tmp_path)
    log = _read(damaged, tmp_path, salvage=True)
    everything = sum((m for _, m in _chunks(small)), Counter())
    assert _messages(log) == everything - lost
    assert log.integrity.damaged_chunks == 1
    assert log.integrity.missing_messages  # the lost chunk leaves holes in the sequences
    assert log.integrity.finished
    assert not log.integrity.ok


def test_recover_skips_a_damaged_chunk_and_says_so(small, tmp_path) -> None:
    damaged, lost = _middle_chunk_damaged(small)
    source = tmp_path / "damaged.mcap"
    source.write_bytes(damaged)
    report = recover(source, tmp_path / "fixed.mcap")
    assert report.damaged_chunks == 1 and not report.lossless
    assert any("CRC" in problem for problem in report.problems)
    fixed = open_log(tmp_path / "fixed.mcap")
    assert fixed.integrity.finished
    total = sum(sum(m.values()) for _, m in _chunks(small))
    assert fixed.message_count == total - sum(lost.values())
    assert fixed.attachments["rig.yaml"].data == ATTACHMENTS[1][2]


def test_recover_of_a_whole_log_is_lossless(small, tmp_path) -> None:
    source = tmp_path / "whole.mcap"
    source.write_bytes(small)
    report = recover(source, tmp_path / "copy.mcap")
    assert report.lossless
    original, copy = open_log(source), open_log(tmp_path / "copy.mcap")
    assert _messages(copy) == _messages(original)
    for topic in original.topics:
        a = original.tables[topic].drop(columns=[])
        b = copy.tables[topic]
        assert a.equals(b), topic
    assert copy.metadata["benchrig"] == original.metadata["benchrig"]
