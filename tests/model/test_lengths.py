"""Link lengths: validation, presets of the paper, overrides."""

import pytest

from benchrig.errors import GeometryError, InputError
from benchrig.model import PRESET_ORDER, PRESETS, LinkLengths, preset, resolve_lengths


def test_nine_presets_follow_the_paper_table():
    assert len(PRESET_ORDER) == 9
    base = PRESETS["baseline"]
    assert base.as_dict() == pytest.approx(
        {"A": 0.10, "B": 0.20, "C": 0.20, "D": 0.10, "E": 0.05, "N": 0.10}
    )
    # Each non-baseline preset changes exactly one symmetric pair (or one link) of the baseline.
    changed = {
        name: sorted(k for k, v in PRESETS[name].as_dict().items() if v != base.as_dict()[k])
        for name in PRESET_ORDER
        if name != "baseline"
    }
    assert changed == {
        "retracted-AD": ["A", "D"],
        "elongated-AD": ["A", "D"],
        "retracted-BC": ["B", "C"],
        "elongated-BC": ["B", "C"],
        "retracted-E": ["E"],
        "elongated-E": ["E"],
        "retracted-N": ["N"],
        "elongated-N": ["N"],
    }
    assert PRESETS["retracted-BC"].B == pytest.approx(0.15)
    assert PRESETS["elongated-N"].N == pytest.approx(0.20)
    assert PRESETS["retracted-E"].E == 0.0


@pytest.mark.parametrize(
    ("field", "value", "text"),
    [
        ("A", 0.0, "A = 0 m: must be > 0"),
        ("C", -0.1, "C = -0.1 m"),
        ("E", -0.01, "E = -0.01 m"),
        ("N", float("nan"), "finite"),
    ],
)
def test_invalid_lengths_are_refused_with_the_link_named(field, value, text):
    lengths = {"A": 0.1, "B": 0.2, "C": 0.2, "D": 0.1, "E": 0.05, "N": 0.1, field: value}
    with pytest.raises(GeometryError, match=text):
        LinkLengths(**lengths)


def test_overrides_replace_one_length_and_keep_the_rest():
    lengths = resolve_lengths("retracted-BC", {"N": 0.13})
    assert lengths.N == pytest.approx(0.13)
    assert lengths.B == pytest.approx(0.15)
    with pytest.raises(GeometryError, match="unknown link 'Q'"):
        lengths.with_overrides(Q=0.1)


def test_unknown_preset_suggests_the_closest_name():
    with pytest.raises(InputError, match="did you mean 'elongated-N'"):
        preset("elongate-N")
