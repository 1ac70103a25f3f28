"""The pieces of the human path, one at a time: what a person may type as a reading, the line
reader and the terminal prompter (on a pipe), --yes, the prompts' words, and the bad inputs
refused before anything moves."""

from __future__ import annotations

import io
import os
import threading
from pathlib import Path

import pytest
from rich.console import Console

from benchrig.cli.prompter import LineReader, TerminalOperator, YesOperator
from benchrig.devices import STANDARD_GRAVITY_M_S2, ManualScale
from benchrig.errors import DeviceError, FaultError, RigError, RunInterrupted
from benchrig.protocol import load_rig
from benchrig.runner import prompts
from benchrig.runner.operator import Answer, Prompt
from benchrig.runner.rigs import sim_scale_params

FIXTURES = Path(__file__).resolve().parents[2] / "fixtures" / "protocols"
LB_N = 0.45359237 * STANDARD_GRAVITY_M_S2


@pytest.mark.parametrize(
    ("typed", "force_n", "unit"),
    [
        ("10.6", 10.6 * STANDARD_GRAVITY_M_S2, "kg"),
        (" 10.6 KG ", 10.6 * STANDARD_GRAVITY_M_S2, "kg"),
        ("104 N", 104.0, "N"),
        ("104n", 104.0, "N"),
        ("23 lb", 23 * LB_N, "lb"),
        ("23 lbs", 23 * LB_N, "lb"),
        (".5", 0.5 * STANDARD_GRAVITY_M_S2, "kg"),
        ("0", 0.0, "kg"),
    ],
)
def test_a_typed_reading_is_a_number_with_kg_n_or_lb(typed, force_n, unit):
    reading = ManualScale(lambda _: "").parse(typed)
    assert reading.force_n == pytest.approx(force_n)
    assert (reading.unit, reading.source, reading.raw) == (unit, "manual", typed)


@pytest.mark.parametrize(
    ("typed", "reason"),
    [
        ("ten", "'ten' is not a scale reading"),
        ("", "'' is not a scale reading"),
        ("10.6 g", "unit 'g' is not accepted"),
        ("10.6 kgf", "unit 'kgf' is not accepted"),
        ("-3", "negative: a crane scale reads the cable's tension"),
        ("1O.6", "not a scale reading"),
        ("10,6", "not a scale reading"),
    ],
)
def test_what_is_no_reading_is_refused_with_the_reason(typed, reason):
    with pytest.raises(DeviceError, match=reason):
        ManualScale(lambda _: "").parse(typed)


def test_the_line_reader_gives_one_line_at_a_time_and_then_the_end():
    read_fd, write_fd = os.pipe()
    reader = LineReader(read_fd)
    try:
        assert reader.readline(0.01) is None  # nothing typed yet
        os.write(write_fd, b"3.0\r\nundo\n29")
        assert reader.readline(0.5) == "3.0"
        assert reader.readline(0.5) == "undo"
        assert reader.readline(0.01) is None  # "29" has no newline yet
        os.close(write_fd)
        assert reader.readline(0.5) == "29"
        with pytest.raises(EOFError):
            reader.readline(0.5)
    finally:
        os.close(read_fd)


class _Keys:
    """A person typing into the prompter through a pipe (its standard input)."""

    def __init__(self, *lines: str) -> None:
        self.read_fd, self.write_fd = os.pipe()
        os.write(self.write_fd, "".join(f"{line}\n" for line in lines).encode())
        self.screen = io.StringIO()
        console = Console(file=self.screen, width=200, color_system=None)
        self.operator = TerminalOperator(console, fd=self.read_fd)

    def close(self) -> None:
        for fd in (self.read_fd, self.write_fd):
            os.close(fd)


@pytest.fixture
def keys():
    made: list[_Keys] = []

    def make(*lines: str) -> _Keys:
        made.append(_Keys(*lines))
        return made[-1]

    yield make
    for k in made:
        k.close()


def test_a_confirmation_takes_enter_or_y_and_asks_again_otherwise(keys):
    k = keys("no", "later", "Y")
    answer = k.operator.ask(Prompt("[baseline · repeat 1 of 5] Clamp.\nWhen done: Enter", "clamp"))
    assert answer == Answer("Y", "operator")
    assert k.screen.getvalue().count("press Enter or type y once done") == 2
    assert keys("").operator.ask(Prompt("go", None)).text == "y"  # Enter on its own


def test_a_reading_shows_the_display_and_enter_looks_again(keys):
    k = keys("", "", "3.1 kg")
    shown = iter(["2.8 kg (moving)", "3.0 kg (moving)", "3.1 kg (steady)"])
    prompt = Prompt(
        "[baseline · reading 1 of 3] Read", "read_scale", "reading", lambda: next(shown)
    )
    assert k.operator.ask(prompt).text == "3.1 kg"
    screen = k.screen.getvalue()
    assert [
        line.split(": ", 1)[1].split("   ")[0] for line in screen.splitlines() if "display" in line
    ] == [
        "2.8 kg (moving)",
        "3.0 kg (moving)",
        "3.1 kg (steady)",
    ]


def test_a_reading_without_a_display_says_nothing_was_typed(keys):
    k = keys("", "skip")
    assert k.operator.ask(Prompt("Read", "read_scale", "reading")).text == "skip"
    assert "nothing typed" in k.screen.getvalue()


def test_a_waiting_prompt_prints_notices_and_stops_on_a_fault(keys):
    k = keys()  # nobody types
    faulted = threading.Event()

    def check() -> None:
        if faulted.is_set():
            raise FaultError("motor A stopped answering")

    prompt = Prompt("Read", "read_scale", "reading", check=check)
    threading.Timer(0.1, prompt.notices.post, ("the current was ramped down",)).start()
    threading.Timer(0.3, faulted.set).start()
    with pytest.raises(FaultError, match="stopped answering"):
        k.operator.ask(prompt)
    assert "! the current was ramped down" in k.screen.getvalue()


def test_the_end_of_the_input_at_a_prompt_is_an_interrupt(keys):
    k = keys()
    os.close(k.write_fd)
    k.write_fd = os.open(os.devnull, os.O_RDONLY)  # closed once more by the fixture
    with pytest.raises(RunInterrupted, match="input ended at a prompt"):
        k.operator.ask(Prompt("Clamp", "clamp"))


def test_yes_confirms_but_never_types_a_reading(keys):
    k = keys("2.9")
    screen = io.StringIO()
    yes = YesOperator(Console(file=screen, color_system=None), k.operator)
    assert yes.ask(Prompt("[baseline] Clamp.\nWhen done", "clamp")) == Answer("yes", "--yes")
    assert yes.ask(Prompt("Read", "read_scale", "reading")) == Answer("2.9", "operator")
    assert "operator (--yes): [baseline] Clamp. -> yes" in screen.getvalue()


def test_a_reading_prompt_says_where_what_and_what_to_type():
    where = prompts.Where("retracted-BC", 1, 5)
    text = prompts.reading(where, 2, 3, peak=False, unit="kg", held="A +1.00 A, D -1.00 A")
    assert text.startswith("[retracted-BC · repeat 2 of 5 · reading 2 of 3] Read the crane scale")
    assert "(current held: A +1.00 A, D -1.00 A)" in text
    for part in ("kg, N or lb", "(no unit: kg)", "'undo'", "'skip'", "Ctrl-C"):
        assert part in text
    assert "PEAK-HOLD" in prompts.reading(where, 1, 1, peak=True, unit="kg", held="")
    again = prompts.reading(where, 1, 3, peak=False, unit="kg", held="", problem="'x' is no")
    assert again.startswith("not taken: 'x' is no\n[retracted-BC")
    assert prompts.confirmation(where, "Clamp the foot").endswith(prompts.CONFIRM_HINT)


def _rig(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "rig.yaml"
    path.write_text(text)
    return path


def test_peak_readings_need_a_manual_scale_and_a_manual_scale_needs_samples(
    run_cli, tmp_path, rig_text
):
    serial = run_cli("validate", str(FIXTURES / "peak_pull.yaml"))
    assert serial.exit_code == 2
    assert "peak_pull.yaml:" in serial.stderr and "sample_scale.peak" in serial.stderr
    protocol = tmp_path / "by_duration.yaml"
    protocol.write_text(
        (FIXTURES / "typed_pull.yaml").read_text().replace("samples: 3", "duration: 1 s")
    )
    manual = _rig(tmp_path, rig_text())
    result = run_cli("validate", str(protocol), "--rig", str(manual))
    assert result.exit_code == 2
    assert "sample_scale.duration" in result.stderr and "give samples: N" in result.stderr


def test_rehearse_is_for_a_simulated_rig(run_cli, tmp_path, rig_text, monkeypatch):
    monkeypatch.chdir(tmp_path)  # "runs" of this directory only (a clone may hold its own)
    hardware_text = rig_text().replace("simulated: true", "simulated: false")
    hardware = _rig(tmp_path, hardware_text.split("\nsim:")[0])
    one_pull = str(FIXTURES / "one_pull.yaml")
    result = run_cli("run", one_pull, "--rig", str(hardware), "--rehearse", "--out", "runs")
    assert result.exit_code == 2
    assert "--rehearse is for a simulated rig" in result.stderr
    assert not Path("runs").exists()


def test_the_twin_display_follows_the_rig_and_its_sim_scale_section(tmp_path, rig_text):
    text = rig_text().replace("  sign: -1\n", "  sign: -1\n  resolution: 0.5 kg\n", 1)
    params = sim_scale_params(load_rig(_rig(tmp_path, text)).model)
    assert params.resolution_kg == pytest.approx(0.5)
    tuned = text.replace("sim:\n", "sim:\n  scale: {settle_time_constant_s: 0.0, noise_n: 0.1}\n")
    params = sim_scale_params(load_rig(_rig(tmp_path, tuned)).model)
    assert (params.settle_time_constant_s, params.noise_n) == (0.0, 0.1)
    typo = text.replace("sim:\n", "sim:\n  scale: {settle_time_constant: 0.0}\n")
    with pytest.raises(RigError, match="did you mean 'settle_time_constant_s'"):
        sim_scale_params(load_rig(_rig(tmp_path, typo)).model)
