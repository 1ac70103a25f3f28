"""Export: one table per channel in Parquet or CSV, CAN frames decoded by a given decoder."""

from __future__ import annotations

import json
from typing import Literal

import pandas as pd
import pytest
from recordkit import ATTACHMENTS, Truth

from benchrig.errors import LogError
from benchrig.record import CanFrame, export, open_log, table_stem


def _decoder(frame: CanFrame) -> dict[str, object] | None:
    """A stand-in for the AK60 codec: the frame's number, and which way it went."""
    if frame.arbitration_id == 0x2969 and frame.direction == "rx":
        return {"number": int.from_bytes(frame.data, "little"), "way": frame.direction}
    if frame.arbitration_id == 0x2968:
        raise ValueError("no reply on this id")
    return None


def test_topic_file_names() -> None:
    assert table_stem("/motor/A/state") == "motor.A.state"
    assert table_stem("/can/rx") == "can.rx"
    assert table_stem("/odd topic/x?") == "odd_topic.x_"


@pytest.mark.parametrize("to", ["parquet", "csv"])
def test_every_channel_is_a_table(run_log: Truth, tmp_path, to: Literal["parquet", "csv"]) -> None:
    log = open_log(run_log.path)
    manifest = export(log, to, tmp_path)
    assert {t["topic"] for t in manifest["tables"]} == set(log.topics)
    for entry in manifest["tables"]:
        path = tmp_path / entry["file"]
        back = pd.read_parquet(path) if to == "parquet" else pd.read_csv(path)
        assert len(back) == entry["rows"] == len(log.tables[entry["topic"]])
        assert list(back.columns) == entry["columns"]
        assert entry["columns"][0] == "log_time"
    saved = json.loads((tmp_path / "manifest.json").read_text())
    assert saved["tables"] == manifest["tables"]
    assert "no frame decoder" in " ".join(saved["notes"])
    for name, _, data in ATTACHMENTS:
        assert (tmp_path / "attachments" / name).read_bytes() == data


def test_parquet_keeps_types_and_log_time_is_a_plain_column(run_log: Truth, tmp_path) -> None:
    import duckdb
    import pyarrow.parquet as pq

    log = open_log(run_log.path)
    export(log, "parquet", tmp_path)
    path = tmp_path / "motor.A.state.parquet"
    back = pd.read_parquet(path)
    original = log.tables["/motor/A/state"]
    # pandas, pyarrow and duckdb see the same columns: log_time first, no pandas index.
    assert isinstance(back.index, pd.RangeIndex)
    assert back["log_time"].tolist() == original.index.tolist()
    assert str(back["log_time"].dtype) == "datetime64[ns, UTC]"
    assert pq.read_schema(path).names == list(back.columns)
    duck = duckdb.sql(f"SELECT * FROM read_parquet('{path}')").columns
    assert duck == list(back.columns)
    assert back["error"].dtype == original["error"].dtype
    pd.testing.assert_series_equal(
        back["position_rad"], original["position_rad"].reset_index(drop=True)
    )


def test_a_folder_with_files_is_kept_unless_forced(run_log: Truth, tmp_path) -> None:
    log = open_log(run_log.path)
    (tmp_path / "keep.txt").write_text("mine")
    with pytest.raises(LogError, match="--force"):
        export(log, "csv", tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.txt"]  # nothing written
    manifest = export(log, "csv", tmp_path, overwrite=True)
    assert (tmp_path / manifest["tables"][0]["file"]).is_file()
    assert (tmp_path / "keep.txt").read_text() == "mine"
    export(log, "csv", tmp_path / "new" / "folder")  # a new or empty folder needs no --force


def test_can_frames_get_decoded_columns(run_log: Truth, tmp_path) -> None:
    manifest = export(open_log(run_log.path), "parquet", tmp_path, decode_can=_decoder)
    assert all(t["can_decoded"] for t in manifest["tables"] if t["topic"].startswith("/can/"))
    rx = pd.read_parquet(tmp_path / "can.rx.parquet")  # replies on 0x2969: decoded
    numbers = [int.from_bytes(bytes.fromhex(h), "little") for h in rx["data_hex"]]
    assert rx["decoded.number"].tolist() == numbers
    assert rx["decoded.way"].eq("rx").all()
    tx = pd.read_parquet(tmp_path / "can.tx.parquet")  # the decoder raises on 0x2968
    assert tx["decoded.decode_error"].str.contains("ValueError: no reply on this id").all()
    assert len(tx) == len(run_log.can["/can/tx"])


def test_a_bad_format_is_an_input_error(run_log: Truth, tmp_path) -> None:
    with pytest.raises(LogError, match="parquet or csv"):
        export(open_log(run_log.path), "xlsx", tmp_path)  # type: ignore[arg-type]


def test_a_decoder_mixing_types_in_a_field_still_exports(run_log: Truth, tmp_path) -> None:
    def mixed(frame: CanFrame) -> dict[str, object]:
        first = frame.data[0]  # rx frames are the odd ones: 1, 3, 5, ...
        return {"value": first if first % 4 == 1 else f"text {first}"}

    export(open_log(run_log.path), "parquet", tmp_path, decode_can=mixed)
    rx = pd.read_parquet(tmp_path / "can.rx.parquet")
    assert set(rx["decoded.value"].map(type)) == {str}
    assert rx["decoded.value"].iloc[:2].tolist() == ["1", "text 3"]
