"""Fixtures of the operator tests: simulated rigs whose scale a person reads (manual), and
`benchrig run` spawned on a pseudo-terminal (pexpect) as a person at a terminal runs it."""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Iterator
from importlib import resources
from pathlib import Path

import pexpect
import pytest

ROOT = Path(__file__).resolve().parents[2]
FIXTURES = ROOT / "fixtures" / "protocols"
SIM_RIG = resources.files("benchrig.data").joinpath("sim-rig.yaml").read_text()


def manual_rig_text(*, operator: str | None = "simulated-operator", hold_s: float = 60.0) -> str:
    """The built-in simulated rig with a manual scale (read off the twin's display), its
    operator (None: ``operator: null``) and its hold limit while prompting."""
    text = SIM_RIG.replace("  kind: serial\n", "  kind: manual\n")
    text = text.replace("  hold_while_prompting: 60 s", f"  hold_while_prompting: {hold_s:g} s")
    name = "null" if operator is None else operator
    text = text.replace("operator: simulated-operator\n", f"operator: {name}\n")
    assert "kind: manual" in text and f"hold_while_prompting: {hold_s:g} s" in text
    return text


@pytest.fixture(scope="session")
def rig_text() -> Callable[..., str]:
    """``rig_text(operator=..., hold_s=...)`` -> the text of a manual-scale simulated rig."""
    return manual_rig_text


@pytest.fixture
def manual_rig(tmp_path: Path) -> Callable[..., Path]:
    """``manual_rig(operator=..., hold_s=...)`` -> the path of such a rig file."""

    def write(**options: object) -> Path:
        path = tmp_path / "manual-rig.yaml"
        path.write_text(manual_rig_text(**options))  # type: ignore[arg-type]
        return path

    return write


class Terminal:
    """`benchrig run ...` on a pseudo-terminal: what a person sees, and their keys."""

    def __init__(self, args: list[str], cwd: Path) -> None:
        env = {**os.environ, "NO_COLOR": "1", "TERM": "dumb", "COLUMNS": "200"}
        self.child = pexpect.spawn(
            sys.executable,
            ["-m", "benchrig", *args],
            cwd=str(cwd),
            env=env,
            encoding="utf-8",
            timeout=60,
            dimensions=(60, 200),
        )
        self.seen: list[str] = []

    def expect(self, pattern: str) -> str:
        """Wait for ``pattern`` (a regular expression) and return what came before it."""
        self.child.expect(pattern)
        before = str(self.child.before) + str(self.child.after)
        self.seen.append(before)
        return before

    def answer(self, prompt: str, text: str) -> str:
        """Wait for ``prompt`` and its input marker, then type ``text`` and Enter."""
        before = self.expect(prompt)
        before += self.expect("> ")
        self.child.sendline(text)
        return before

    def finish(self) -> int:
        """Wait for the run to end; its exit code."""
        self.child.expect(pexpect.EOF)
        self.seen.append(str(self.child.before))
        self.child.close()
        return int(self.child.exitstatus if self.child.exitstatus is not None else -1)

    @property
    def transcript(self) -> str:
        """Everything the terminal showed so far."""
        return "".join(self.seen)


@pytest.fixture
def terminal(tmp_path: Path) -> Iterator[Callable[..., Terminal]]:
    """``terminal("run", PROTOCOL, ...)`` -> a Terminal; killed at the end if still running."""
    opened: list[Terminal] = []

    def spawn(*args: str) -> Terminal:
        term = Terminal(list(args), tmp_path)
        opened.append(term)
        return term

    yield spawn
    for term in opened:
        term.child.close(force=True)  # kills it if still running; closes the pty either way
