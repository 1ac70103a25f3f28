"""benchrig's own MCAP writer against python-mcap's readers: every message back, in order, the
summary's statistics and indexes right, every CRC checked, the same messages as python-mcap's
own writer given the same input."""

from __future__ import annotations

import io
import random
import struct
import zlib

import pytest
import zstandard
from mcap.reader import NonSeekingReader, SeekingReader
from mcap.writer import CompressionType, Writer

from benchrig.record.mcap_writer import McapWriter

TOPICS = ("/can/tx", "/can/rx", "/motor/A/state")


def _input(seed: int, count: int) -> list[tuple[int, int, int, bytes]]:
    """(channel index, log time, sequence, payload): times mostly rising, a few out of order
    (threads stamp before they queue), payloads of varied length."""
    rng = random.Random(seed)
    t = 1_700_000_000_000_000_000
    rows = []
    for i in range(count):
        t += rng.randrange(0, 200_000)
        jitter = -rng.randrange(0, 50_000) if rng.random() < 0.1 else 0
        payload = bytes(rng.randrange(256) for _ in range(rng.randrange(0, 90)))
        rows.append((rng.randrange(len(TOPICS)), t + jitter, i, payload))
    return rows


def _write(writer: McapWriter | Writer, rows: list[tuple[int, int, int, bytes]]) -> None:
    writer.start(profile="", library="test")
    schema = writer.register_schema("benchrig.Test", "jsonschema", b"{}")
    channels = [writer.register_channel(t, "json", schema, {"k": "v"}) for t in TOPICS]
    for i, (c, t, seq, payload) in enumerate(rows):
        if i == len(rows) // 3:
            writer.add_metadata("middle", {"at": str(i)})
        if i == len(rows) // 2:
            writer.add_attachment(t, t, "note.txt", "text/plain", b"half way")
        writer.add_message(channels[c], t, payload, t + 1, seq)
    writer.finish()


def _ours(rows, chunk_size: int, compression: str) -> bytes:
    out = io.BytesIO()
    _write(McapWriter(out, chunk_size=chunk_size, compression=compression), rows)
    return out.getvalue()


def _stock(rows, chunk_size: int) -> bytes:
    out = io.BytesIO()
    writer = Writer(
        out, chunk_size=chunk_size, compression=CompressionType.ZSTD, enable_data_crcs=True
    )
    _write(writer, rows)
    return out.getvalue()


def _messages(reader) -> list[tuple[str, int, int, int, bytes]]:
    return [
        (channel.topic, m.log_time, m.publish_time, m.sequence, m.data)
        for _, channel, m in reader.iter_messages(log_time_order=False)
    ]


@pytest.mark.parametrize(
    ("chunk_size", "compression"), [(64, "zstd"), (4096, "zstd"), (1 << 20, "lz4"), (900, "")]
)
def test_the_stock_readers_read_every_message_back_in_order(chunk_size, compression):
    rows = _input(chunk_size, 1500)
    data = _ours(rows, chunk_size, compression)
    expected = [(TOPICS[c], t, t + 1, seq, p) for c, t, seq, p in rows]
    seeking = SeekingReader(io.BytesIO(data), validate_crcs=True)
    assert _messages(seeking) == expected  # file order, every CRC checked on the way
    streaming = NonSeekingReader(io.BytesIO(data), validate_crcs=True)
    assert _messages(streaming) == expected
    in_time = [(m.log_time, m.sequence) for _, _, m in seeking.iter_messages()]
    assert in_time == sorted((t, seq) for _, t, seq, _ in rows)  # through the chunk indexes
    rx = seeking.iter_messages(topics=["/can/rx"], log_time_order=False)
    assert [m.sequence for _, _, m in rx] == [seq for c, _, seq, _ in rows if c == 1]
    assert [a.data for a in seeking.iter_attachments()] == [b"half way"]
    assert [m.metadata for m in seeking.iter_metadata()] == [{"at": "500"}]


def test_the_summary_counts_and_indexes_what_the_file_holds():
    rows = _input(7, 3000)
    data = _ours(rows, 2048, "zstd")
    summary = SeekingReader(io.BytesIO(data), validate_crcs=True).get_summary()
    stats = summary.statistics
    assert stats.message_count == len(rows)
    assert stats.message_start_time == min(t for _, t, _, _ in rows)
    assert stats.message_end_time == max(t for _, t, _, _ in rows)
    by_topic = {summary.channels[cid].topic: n for cid, n in stats.channel_message_counts.items()}
    assert by_topic == {t: sum(1 for c, *_ in rows if TOPICS[c] == t) for t in TOPICS}
    assert stats.chunk_count == len(summary.chunk_indexes) > 10
    seen = 0
    for index in summary.chunk_indexes:
        chunk = data[index.chunk_start_offset : index.chunk_start_offset + index.chunk_length]
        assert chunk[0] == 0x06
        start, end, size, crc = struct.unpack_from("<QQQI", chunk, 9)
        name_length = struct.unpack_from("<I", chunk, 37)[0]
        body = chunk[41 + name_length + 8 :]
        records = zstandard.ZstdDecompressor().decompress(body, max_output_size=size)
        assert (len(records), zlib.crc32(records)) == (size, crc)
        assert (start, end) == (index.message_start_time, index.message_end_time)
        for channel_id, offset in index.message_index_offsets.items():
            assert data[offset] == 0x07
            length, cid, entries = struct.unpack_from("<QHI", data, offset + 1)
            assert cid == channel_id and length == 2 + 4 + entries
            for k in range(entries // 16):
                t, at = struct.unpack_from("<QQ", data, offset + 15 + 16 * k)
                # each entry points at a message record of that channel and log time
                opcode, _, rec_channel, _, rec_time = struct.unpack_from("<BQHIQ", records, at)
                assert (opcode, rec_channel, rec_time) == (0x05, channel_id, t)
                assert start <= t <= end
                seen += 1
    assert seen == len(rows)


def test_the_same_input_reads_back_the_same_as_from_python_mcaps_writer():
    rows = _input(3, 2000)
    ours = SeekingReader(io.BytesIO(_ours(rows, 5000, "zstd")), validate_crcs=True)
    stock = SeekingReader(io.BytesIO(_stock(rows, 5000)), validate_crcs=True)
    assert _messages(ours) == _messages(stock)
    assert [(s.name, s.data) for s in ours.get_summary().schemas.values()] == [
        (s.name, s.data) for s in stock.get_summary().schemas.values()
    ]
    assert [(c.topic, c.metadata) for c in ours.get_summary().channels.values()] == [
        (c.topic, c.metadata) for c in stock.get_summary().channels.values()
    ]
