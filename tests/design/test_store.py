"""The sweep's Parquet dataset: atomic parts, readable by pandas, pyarrow and duckdb; resume."""

import numpy as np
import pandas as pd
import pyarrow.dataset as ds
import pytest

from benchrig.design import DesignSpace, SweepSettings, evaluate_batch, parse_vary
from benchrig.design.store import done_ids, open_output, read_results, write_part
from benchrig.design.sweep import plan_sweep, sweep_metadata
from benchrig.errors import InputError

SETTINGS = SweepSettings(resolution_m=0.005)
SPACE = DesignSpace.build("baseline", [parse_vary("N=0:6cm:2cm")])


def _write_two_parts(out):
    plan = plan_sweep(SPACE, SETTINGS, out)
    for chunk in (plan.todo[:2], plan.todo[2:]):
        write_part(out, evaluate_batch(SETTINGS, chunk, plan.table[chunk]))


def test_parts_are_readable_by_pandas_pyarrow_and_duckdb(tmp_path):
    duckdb = pytest.importorskip("duckdb")
    out = tmp_path / "results.parquet"
    _write_two_parts(out)
    assert sorted(p.name for p in out.iterdir()) == [
        "_sweep.json",
        "part-000000000-000000001.parquet",
        "part-000000002-000000003.parquet",
    ]  # no temporary file left behind
    frame = pd.read_parquet(out).sort_values("design_id")
    assert frame["N_m"].tolist() == [0.0, 0.02, 0.04, 0.06]
    assert ds.dataset(out, format="parquet").count_rows() == 4
    con = duckdb.connect()
    try:
        n, mean_area = con.execute(
            f"SELECT count(*), avg(area_m2) FROM read_parquet('{out}/*.parquet')"
        ).fetchone()
    finally:
        con.close()
    assert n == 4 and mean_area == pytest.approx(frame["area_m2"].mean())
    pd.testing.assert_frame_equal(read_results(out), frame.reset_index(drop=True))


def test_an_existing_sweep_is_never_overwritten(tmp_path):
    out = tmp_path / "r"
    _write_two_parts(out)
    with pytest.raises(InputError, match="pass --resume"):
        plan_sweep(SPACE, SETTINGS, out)
    assert len(list(out.glob("part-*"))) == 2
    (tmp_path / "file").write_text("x")
    with pytest.raises(InputError, match="not a directory"):
        plan_sweep(SPACE, SETTINGS, tmp_path / "file")


def test_resume_skips_done_designs_and_refuses_other_settings(tmp_path):
    out = tmp_path / "r"
    plan = plan_sweep(SPACE, SETTINGS, out)
    write_part(out, evaluate_batch(SETTINGS, plan.todo[1:3], plan.table[plan.todo[1:3]]))
    again = plan_sweep(SPACE, SETTINGS, out, resume=True)
    assert again.todo.tolist() == [0, 3] and again.already_done == 2
    assert done_ids(out) == {1, 2}
    other = SweepSettings(resolution_m=0.002)
    with pytest.raises(InputError, match="field 'settings'"):
        plan_sweep(SPACE, other, out, resume=True)
    with pytest.raises(InputError, match="field 'space'"):
        plan_sweep(
            DesignSpace.build("baseline", [parse_vary("N=0:8cm:2cm")]), SETTINGS, out, resume=True
        )


def test_a_sweep_that_wrote_no_part_can_be_started_again(tmp_path):
    out = tmp_path / "r"
    plan_sweep(SPACE, SETTINGS, out)  # e.g. the scheduler could not be reached
    other = SweepSettings(resolution_m=0.004)
    assert plan_sweep(SPACE, other, out).todo.size == 4
    assert plan_sweep(SPACE, other, out, resume=True).already_done == 0


def test_resume_into_an_empty_directory_starts_the_sweep(tmp_path):
    assert open_output(tmp_path / "new", sweep_metadata(SPACE, SETTINGS), resume=True) == set()
    assert (tmp_path / "new" / "_sweep.json").exists()
    assert np.array_equal(
        plan_sweep(SPACE, SETTINGS, tmp_path / "new", resume=True).todo, np.arange(4)
    )
