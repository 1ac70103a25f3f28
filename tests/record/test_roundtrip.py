"""A run written through the Recorder reads back whole: values, order, types, metadata, files."""

from __future__ import annotations

import math
import threading

import numpy as np
import pandas as pd
import pytest
from mcap.reader import make_reader
from recordkit import ATTACHMENTS, METADATA, Truth, frame, write_run

from benchrig.errors import LogError
from benchrig.record import Recorder, open_log


def test_every_can_frame_reads_back_in_order(run_log: Truth) -> None:
    log = open_log(run_log.path)
    for topic, sent in run_log.can.items():
        table = log.tables[topic]
        assert len(table) == len(sent)
        assert table["data_hex"].tolist() == [bytes(m.data).hex() for m in sent]
        assert table["arbitration_id"].tolist() == [m.arbitration_id for m in sent]
        assert table["is_extended_id"].all()
        assert table["dlc"].tolist() == [8] * len(sent)
        assert not table["is_error_frame"].any()
        assert table["bus"].eq("can0").all()
        assert np.allclose(table["timestamp"], [m.timestamp for m in sent], rtol=0, atol=1e-6)
        assert table["sequence"].tolist() == list(range(len(sent)))


def test_states_and_events_read_back_with_their_values(run_log: Truth) -> None:
    log = open_log(run_log.path)
    for topic, sent in run_log.messages.items():
        got = log.messages(topic)
        assert len(got) == len(sent), topic
        for want, have in zip(sent, got, strict=True):
            flat = {}
            for key, value in want.items():
                if isinstance(value, dict):
                    flat.update({f"{key}.{k}": v for k, v in value.items()})
                else:
                    flat[key] = value
            for key, value in flat.items():
                if isinstance(value, float):
                    assert math.isclose(have[key], value), (topic, key)
                else:
                    assert have[key] == value, (topic, key)


def test_columns_are_typed_and_indexed_by_log_time(run_log: Truth) -> None:
    log = open_log(run_log.path)
    states = log.tables["/motor/A/state"]
    assert isinstance(states.index, pd.DatetimeIndex)
    assert str(states.index.tz) == "UTC"
    assert states.index.name == "log_time"
    assert (states.index.asi8 == states["log_time_ns"].to_numpy()).all()
    assert states.index.is_monotonic_increasing
    assert states["position_rad"].dtype == np.float64
    assert states["torque_nm"].dtype == np.float64  # written as 0.0, 0.5, 1.0 ...
    assert states["error"].dtype == np.int64
    assert states["motor_id"].dtype == np.int64
    assert pd.api.types.is_string_dtype(states["error_name"])
    assert states["joint_angle_rad"].isna().sum() == 40  # None every tenth sample
    geometry = log.tables["/protocol/geometry"]
    assert [c for c in geometry.columns if c.startswith("lengths_m.")] == [
        "lengths_m.A",
        "lengths_m.B",
        "lengths_m.C",
        "lengths_m.D",
        "lengths_m.E",
        "lengths_m.N",
    ]
    lifecycle = log.tables["/run/lifecycle"]
    assert lifecycle["event"].tolist() == ["started", "ended"]
    assert str(lifecycle["exit_code"].dtype) == "Int64"  # null on started, 0 on ended
    assert lifecycle["exit_code"].iloc[1] == 0


def test_attachments_are_byte_identical_and_metadata_present(run_log: Truth) -> None:
    log = open_log(run_log.path)
    for name, media_type, data in ATTACHMENTS:
        assert log.attachments[name].data == data
        assert log.attachments[name].media_type == media_type
    assert log.metadata["benchrig"] == METADATA["benchrig"]
    assert log.metadata["model"] == METADATA["model"]
    recorder = log.metadata["benchrig.recorder"]
    assert recorder["dropped_total"] == "0"
    assert int(recorder["messages_written"]) == log.message_count


def test_a_finished_log_is_checked_and_whole(run_log: Truth) -> None:
    log = open_log(run_log.path)
    integrity = log.integrity
    assert integrity.finished and not integrity.truncated
    assert integrity.data_crc_checked and integrity.summary_crc_checked
    assert integrity.unreadable_bytes == 0
    assert integrity.ok, integrity.describe()
    assert integrity.describe() == []


def test_the_stock_mcap_reader_agrees(run_log: Truth) -> None:
    log = open_log(run_log.path)
    with run_log.path.open("rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert summary.statistics.message_count == log.message_count
        topics = [channel.topic for _, channel, _ in reader.iter_messages()]
    assert sorted(set(topics)) == log.topics
    assert topics.count("/can/rx") == len(run_log.can["/can/rx"])


def test_lifecycle_says_how_the_run_started_and_ended(run_log: Truth) -> None:
    rows = open_log(run_log.path).messages("/run/lifecycle")
    assert rows[0]["event"] == "started"
    assert rows[0]["rig"] == "simulated-bench"
    assert rows[0]["protocol"] == "protocols/pull_force.yaml"
    assert rows[0]["simulated"] is True
    assert rows[1] | {"traceback": None} == rows[1]
    assert (rows[1]["outcome"], rows[1]["reason"], rows[1]["exit_code"]) == (
        "completed",
        "all steps done",
        0,
    )


def test_non_finite_floats_and_numpy_scalars_are_logged(tmp_path) -> None:
    path = tmp_path / "nan.mcap"
    with Recorder(path) as rec:
        rec.write(
            "/model/prediction",
            {
                "configuration": "baseline",
                "repeat": None,
                "sample_index": np.int64(3),
                "fx_n": float("nan"),
                "fy_n": np.float32(2.5),
                "scale_force_n": float("inf"),
                "q_a_rad": 0.1,
                "q_d_rad": 0.2,
                "tau_a_nm": 1.0,
                "tau_d_nm": -1.0,
                "condition_number": 4.0,
            },
        )
    row = open_log(path).tables["/model/prediction"].iloc[0]
    assert math.isnan(row["fx_n"]) and math.isnan(row["scale_force_n"])
    assert row["fy_n"] == 2.5
    assert row["sample_index"] == 3
    assert pd.isna(row["repeat"])


def _record_then_fail(path) -> None:
    with Recorder(path) as rec:
        rec.write_can(frame(1), "tx", "can0")
        raise RuntimeError("boom")


def test_an_exception_in_the_with_block_is_recorded(tmp_path) -> None:
    path = tmp_path / "boom.mcap"
    with pytest.raises(RuntimeError, match="boom"):
        _record_then_fail(path)
    ended = open_log(path).messages("/run/lifecycle")[-1]
    assert ended["outcome"] == "aborted"
    assert ended["reason"] == "RuntimeError: boom"
    assert "Traceback" in ended["traceback"]


def test_close_is_idempotent_joins_its_thread_and_counts_late_writes(tmp_path) -> None:
    rec = Recorder(tmp_path / "late.mcap")
    rec.write_can(frame(0), "rx", "can0")
    rec.close("completed", "done")
    rec.close("aborted", "second close does nothing")
    assert not [t for t in threading.enumerate() if t.name == "benchrig-recorder"]
    rec.write_can(frame(1), "rx", "can0")
    rec.write("/run/event", {"level": "info", "source": "test", "message": "late"})
    assert rec.stats.late == 2
    assert rec.stats.closed
    rows = open_log(tmp_path / "late.mcap").messages("/run/lifecycle")
    assert [r["outcome"] for r in rows] == ["completed"]


def test_unknown_topics_are_refused_unless_given_a_schema(tmp_path) -> None:
    schema = {"title": "test.Probe", "type": "object", "properties": {"x_m": {"type": "number"}}}
    with Recorder(tmp_path / "topics.mcap", extra_schemas={"/probe": schema}) as rec:
        with pytest.raises(ValueError, match="unknown log topic '/moter/A/state'"):
            rec.write("/moter/A/state", {})
        with pytest.raises(ValueError, match="direction"):
            rec.write_can(frame(0), "sideways", "can0")  # type: ignore[arg-type]
        rec.write("/probe", {"x_m": 1})
        rec.write(
            "/stage/N/position", {"axis": "N", "position_mm": 12.5, "target_mm": 20, "moving": True}
        )
    log = open_log(tmp_path / "topics.mcap")
    assert log.channels["/probe"].schema_name == "test.Probe"
    assert log.tables["/probe"]["x_m"].tolist() == [1.0]
    assert log.channels["/stage/N/position"].schema_name == "benchrig.StagePosition"
    assert log.tables["/stage/N/position"]["target_mm"].dtype == np.float64


def test_an_existing_file_is_never_overwritten_by_default(tmp_path) -> None:
    path = tmp_path / "taken.mcap"
    path.write_bytes(b"precious")
    with pytest.raises(FileExistsError):
        Recorder(path)
    assert path.read_bytes() == b"precious"


def test_start_twice_is_an_error(tmp_path) -> None:
    with Recorder(tmp_path / "twice.mcap") as rec:
        rec.start({}, [])
        with pytest.raises(RuntimeError, match="already"):
            rec.start({}, [])


def test_an_empty_recording_opens(tmp_path) -> None:
    path = tmp_path / "empty.mcap"
    Recorder(path).close("aborted", "nothing happened")
    log = open_log(path)
    assert log.topics == ["/run/lifecycle"]
    assert log.integrity.finished


def test_a_missing_file_is_a_log_error(tmp_path) -> None:
    with pytest.raises(LogError, match="no such log file"):
        open_log(tmp_path / "absent.mcap")
    with pytest.raises(LogError, match="directory"):
        open_log(tmp_path)


def test_a_busy_run_loses_nothing(tmp_path) -> None:
    truth = write_run(tmp_path / "busy.mcap", frames=20_000, states=2_000)
    log = open_log(truth.path)
    assert len(log.tables["/can/tx"]) == 10_000
    assert len(log.tables["/motor/D/state"]) == 2_000
    assert not log.integrity.missing_messages


def test_two_threads_on_one_topic_lose_nothing(tmp_path) -> None:
    path = tmp_path / "shared.mcap"
    rec = Recorder(path)

    def send(first: int) -> None:
        for i in range(first, first + 3000):
            rec.write_can(frame(i), "rx", "can1")

    threads = [threading.Thread(target=send, args=(n * 3000,)) for n in range(2)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    rec.close("completed", "")
    table = open_log(path).tables["/can/rx"]
    values = sorted(int.from_bytes(bytes.fromhex(h), "little") for h in table["data_hex"])
    assert values == list(range(6000))
    assert sorted(table["sequence"]) == list(range(6000))


def test_a_field_whose_type_changes_still_reads(tmp_path) -> None:
    schema = {"title": "test.Loose", "type": "object", "properties": {}}
    path = tmp_path / "loose.mcap"
    with Recorder(path, extra_schemas={"/loose": schema}) as rec:
        rec.write("/loose", {"value": 1, "when": "2024-01-01T00:00:00"})
        rec.write("/loose", {"value": "one", "when": "2024-01-02T00:00:00"})
        rec.write("/loose", {"value": [1, 2], "extra": True})
    table = open_log(path).tables["/loose"]
    assert table["value"].tolist() == ["1", '"one"', "[1, 2]"]
    assert table["when"].tolist()[:2] == ["2024-01-01T00:00:00", "2024-01-02T00:00:00"]
    assert table["extra"].tolist()[2] is True


def test_date_like_text_in_extra_fields_stays_text(tmp_path) -> None:
    path = tmp_path / "dates.mcap"
    with Recorder(path) as rec:
        for day in (1, 2):
            rec.write(
                "/run/event",
                {
                    "level": "info",
                    "source": "test",
                    "message": "m",
                    "at": f"2024-01-0{day}T10:00:00",
                },
            )
    events = open_log(path).tables["/run/event"]
    assert events["at"].tolist() == ["2024-01-01T10:00:00", "2024-01-02T10:00:00"]
