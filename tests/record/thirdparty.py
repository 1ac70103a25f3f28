"""Messages of a log as the JSON objects their schemas describe, decoded by third parties:
``json`` for JSON channels, mcap-ros2-support's ``DecoderFactory`` (Foxglove's Python CDR
decoder, not benchrig's) for the CDR channels of the high-rate topics."""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def json_equivalent(decoded: Any) -> dict[str, Any]:
    """A decoded CDR message as its JSON schema's object: byte sequences as ``<name>_hex``,
    NaN as null (as JSON logs carry them)."""
    out: dict[str, Any] = {}
    for name in decoded.__slots__:
        value = getattr(decoded, name)
        if isinstance(value, bytes | bytearray):
            out[f"{name}_hex"] = bytes(value).hex()
        elif isinstance(value, float) and math.isnan(value):
            out[name] = None
        else:
            out[name] = value
    return out


def messages(path: Path) -> Iterator[tuple[Any, str, str, dict[str, Any]]]:
    """``(schema record, topic, message encoding, message as a JSON object)`` in log order."""
    factory = DecoderFactory()
    with path.open("rb") as stream:
        for schema, channel, message in make_reader(stream).iter_messages():
            if channel.message_encoding == "json":
                yield schema, channel.topic, "json", json.loads(message.data)
                continue
            decode = factory.decoder_for(channel.message_encoding, schema)
            assert decode is not None, (channel.topic, channel.message_encoding)
            yield (
                schema,
                channel.topic,
                channel.message_encoding,
                json_equivalent(decode(message.data)),
            )
