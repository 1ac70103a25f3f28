"""Bad input never moves anything and never gives a traceback: fuzzed protocol and rig files,
and corrupted or truncated logs given to the commands that read them."""

from __future__ import annotations

import random
from importlib import resources
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from benchrig.errors import InputError
from benchrig.protocol import load_protocol, load_rig
from benchrig.protocol.planner import make_plan

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = [
    ROOT / "protocols" / "pull_force.yaml",
    ROOT / "protocols" / "walk.yaml",
    ROOT / "fixtures" / "protocols" / "quick_pull.yaml",
]
SIM_RIG = resources.files("benchrig.data").joinpath("sim-rig.yaml").read_bytes()
FUZZ = settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)

scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**6), 10**6),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
    st.sampled_from(["1 A", "-2 s", "15 cm", "3 parsecs", "baseline", "max_fx"]),
)
documents = st.recursive(
    scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4),
        st.dictionaries(
            st.sampled_from(
                [
                    "protocol",
                    "configurations",
                    "steps",
                    "name",
                    "preset",
                    "hold",
                    "duration",
                    "repeat",
                    "times",
                    "pose",
                    "foot",
                    "to",
                    "x",
                ]
            ),
            inner,
            max_size=4,
        ),
    ),
    max_leaves=20,
)


def _plan_or_refuse(path: Path) -> None:
    """Load and plan; only an InputError (exit 2) may come out."""
    try:
        make_plan(load_protocol(path), load_rig(None))
    except InputError as err:
        assert str(err)  # a message, with the file named
        assert str(path) in str(err)


@FUZZ
@given(document=documents)
def test_random_yaml_documents_are_refused_cleanly(tmp_path, document):
    path = tmp_path / "fuzz.yaml"
    path.write_text(yaml.safe_dump(document))
    _plan_or_refuse(path)


def _mutate(text: str, rng: random.Random) -> str:
    lines = text.splitlines()
    for _ in range(rng.randint(1, 3)):
        i = rng.randrange(len(lines))
        choice = rng.randrange(6)
        line = lines[i]
        if choice == 0:
            lines[i] = line.replace(":", "", 1)
        elif choice == 1 and line.strip():
            pos = rng.randrange(len(line))
            lines[i] = line[:pos] + rng.choice("x{}[]-: 9#!&*") + line[pos + 1 :]
        elif choice == 2:
            del lines[i]
            if not lines:
                lines = ["{}"]
        elif choice == 3:
            lines.insert(i, lines[rng.randrange(len(lines))])
        elif choice == 4:
            lines[i] = "  " + line
        else:
            lines[i] = line.replace("1 A", "100 A").replace("s}", "fortnight}").replace("0.", "-0.")
    return "\n".join(lines) + "\n"


# Fewer examples: a mutation that still loads is planned whole (stance searches, uncertainty).
@settings(FUZZ, max_examples=25)
@given(seed=st.integers(0, 2**32 - 1), which=st.sampled_from(range(len(SHIPPED))))
def test_mutated_shipped_protocols_plan_or_are_refused_cleanly(tmp_path, seed, which):
    path = tmp_path / "mutated.yaml"
    path.write_text(_mutate(SHIPPED[which].read_text(), random.Random(seed)))
    _plan_or_refuse(path)


@FUZZ
@given(seed=st.integers(0, 2**32 - 1))
def test_mutated_rig_files_load_or_are_refused_cleanly(tmp_path, seed):
    path = tmp_path / "rig.yaml"
    path.write_text(_mutate(SIM_RIG.decode(), random.Random(seed)))
    try:
        load_rig(path)
    except InputError as err:
        assert str(path) in str(err)


LOG = ROOT / "fixtures" / "logs" / "quick_pull_pass.mcap"


@pytest.mark.parametrize("command", [["replay"], ["export", "--to", "csv"], ["report"]])
@settings(
    max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(data=st.data())
def test_corrupted_and_cut_logs_give_a_clear_message_or_what_they_hold(
    run_cli, tmp_path, command, data
):
    raw = bytearray(LOG.read_bytes())
    if data.draw(st.booleans(), label="cut"):
        raw = raw[: data.draw(st.integers(0, len(raw) - 1), label="offset")]
    else:
        for _ in range(data.draw(st.integers(1, 8), label="flips")):
            at = data.draw(st.integers(0, len(raw) - 1), label="at")
            raw[at] ^= 1 << data.draw(st.integers(0, 7), label="bit")
    path = tmp_path / "damaged.mcap"
    path.write_bytes(bytes(raw))
    args = [command[0], str(path), *command[1:]]
    if command[0] == "export":
        args.append(str(tmp_path / "out"))
    if command[0] == "report":
        args += ["--out", str(tmp_path / "report")]
    result = run_cli(*args)
    # replay and export: 0 (what it holds) or 2 (unreadable); report: 0/1 (verdict) or 2.
    assert result.exit_code in ((0, 1, 2) if command[0] == "report" else (0, 2)), result.stderr
    assert "Traceback" not in result.stderr
    if result.exit_code == 2:
        assert result.stderr.startswith("error: ")
