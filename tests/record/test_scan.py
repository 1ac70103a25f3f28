"""The scan against the stock reader: what its docstring claims, the pool, salvage past damage.

``record/scan.py`` says the stock ``mcap`` reader does read a cut file (up to the cut) and stops
at damage, where salvage goes on; these tests hold it to that, and hold the chunks located on
the thread pool to the chunks located in line.
"""

from __future__ import annotations

import io
import struct
from collections import Counter
from pathlib import Path

import pytest
from mcap.data_stream import ReadDataStream
from mcap.reader import NonSeekingReader, make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import breakup_chunk
from recordkit import METADATA, frame, state

from benchrig.errors import BenchrigError, CorruptLog, LogError
from benchrig.record import Recorder, open_log
from benchrig.record import scan as scan_module
from benchrig.record.framing import MAGIC, OP_MESSAGE_INDEX


def _log(path: Path) -> bytes:
    rec = Recorder(path, chunk_size=2000)
    rec.start(METADATA, [])
    for i in range(400):
        rec.write_can(frame(i), "rx" if i % 2 else "tx", "can0", log_time_ns=1_000 + i)
        if i % 5 == 0:
            rec.write("/motor/A/state", state(i, 104), log_time_ns=1_000 + i)
    rec.close("completed", "done")
    return path.read_bytes()


@pytest.fixture(scope="module")
def data(tmp_path_factory: pytest.TempPathFactory) -> bytes:
    return _log(tmp_path_factory.mktemp("scan") / "scan.mcap")


def _ours(data: bytes, tmp_path: Path, **options: bool) -> Counter[tuple[str, int]]:
    path = tmp_path / "log.mcap"
    path.write_bytes(data)
    log = open_log(path, **options)
    return Counter(
        (topic, seq) for topic in log.topics for seq in log.tables[topic]["sequence"].tolist()
    )


def _stock(data: bytes) -> tuple[Counter[tuple[str, int]], Exception | None]:
    """What the stock non-seeking reader yields, in file order, and how it stopped."""
    seen: Counter[tuple[str, int]] = Counter()
    try:
        reader = NonSeekingReader(io.BytesIO(data))
        for _, channel, message in reader.iter_messages(log_time_order=False):
            seen[(channel.topic, message.sequence)] += 1
    except Exception as err:  # the stock reader raises whatever its parsing hits
        return seen, err
    return seen, None


def test_the_stock_reader_reads_a_cut_log_up_to_the_cut(data, tmp_path) -> None:
    cut = data[: len(data) * 3 // 5]
    stock, stopped = _stock(cut)
    assert stopped is not None  # it cannot tell a cut from damage: it raises at the cut
    assert sum(stock.values()) > 0
    assert _ours(cut, tmp_path) == stock  # the same messages: every complete chunk


def _chunks(data: bytes) -> list[tuple[int, Counter[tuple[str, int]]]]:
    """(offset, messages) of every chunk, read with the stock library."""
    summary = make_reader(io.BytesIO(data)).get_summary()
    assert summary is not None
    found = []
    for index in sorted(summary.chunk_indexes, key=lambda i: i.chunk_start_offset):
        stream = io.BytesIO(data)
        stream.seek(index.chunk_start_offset + 9)
        chunk = Chunk.read(ReadDataStream(stream))
        messages = Counter(
            (summary.channels[record.channel_id].topic, record.sequence)
            for record in breakup_chunk(chunk)
            if isinstance(record, Message)
        )
        found.append((index.chunk_start_offset, messages))
    return found


def _record_end(data: bytes, pos: int) -> int:
    return pos + 9 + struct.unpack_from("<Q", data, pos + 1)[0]


def test_salvage_goes_on_past_a_damaged_chunk_where_the_stock_reader_stops(data, tmp_path):
    chunks = _chunks(data)
    target, lost = chunks[len(chunks) // 3]
    damaged = bytearray(data)
    damaged[_record_end(data, target) - 3] ^= 0x5A  # inside that chunk's compressed records
    stock, stopped = _stock(bytes(damaged))
    assert stopped is not None  # the stock reader stops at the damaged chunk
    with pytest.raises(LogError, match="benchrig log recover"):
        _ours(bytes(damaged), tmp_path)
    salvaged = _ours(bytes(damaged), tmp_path, salvage=True)
    assert salvaged == _ours(data, tmp_path) - lost  # every other chunk, nothing invented
    assert sum(stock.values()) < sum(salvaged.values())


def test_salvage_keeps_an_intact_chunk_whose_message_index_is_damaged(data, tmp_path) -> None:
    chunks = _chunks(data)
    target, messages = chunks[len(chunks) // 2]
    index_at = _record_end(data, target)
    assert data[index_at] == OP_MESSAGE_INDEX  # the chunk's first message index follows it
    damaged = bytearray(data)
    damaged[index_at] = 0xEE  # no such opcode: the framing after the chunk is damaged
    log_messages = _ours(bytes(damaged), tmp_path, salvage=True)
    assert not messages - log_messages  # that chunk was walked record by record, all kept
    assert log_messages == _ours(data, tmp_path)  # the indexes are only an aid: nothing lost


def test_chunks_located_on_the_pool_equal_chunks_located_in_line(data, tmp_path, monkeypatch):
    inline = scan_module.scan_bytes(data)
    monkeypatch.setattr(scan_module, "_POOL_MIN_FILE_BYTES", 0)
    pooled = scan_module.scan_bytes(data)
    assert len(inline.chunks) > 4 and pooled.chunks == inline.chunks
    for channel, blocks in inline.blocks.items():
        assert [b.log_time.tolist() for b in pooled.blocks[channel]] == [
            b.log_time.tolist() for b in blocks
        ]
        assert [b.messages().__next__() for b in pooled.blocks[channel]] == [
            next(b.messages()) for b in blocks
        ]


def test_a_corrupt_file_is_a_benchrig_error_naming_the_byte() -> None:
    with pytest.raises(CorruptLog) as caught:
        scan_module.scan_bytes(MAGIC + b"\x01" + (400).to_bytes(8, "little") + bytes(10))
    assert isinstance(caught.value, LogError) and isinstance(caught.value, BenchrigError)
    assert caught.value.exit_code == 2
    assert caught.value.offset == len(MAGIC)
