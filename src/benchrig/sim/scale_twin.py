"""A crane-scale indicator twin: streams ``ST,GS,+0010.6kg`` lines on a pty at about 10 Hz.

It reads the world's cable tension, settles towards it (first order), adds noise, shows 0.1 kg
resolution, flags ST when the display holds still and US while it moves, OL above capacity. It
also keeps a peak-hold value (the largest shown since the last reset), and tells a person
looking at it what it shows (:meth:`ScaleTwin.display`).
"""

from __future__ import annotations

import math
import random
import threading
import time
from dataclasses import dataclass

from benchrig.devices.scale_format import STANDARD_GRAVITY_M_S2, format_scale_line
from benchrig.sim.legs_world import LegWorlds
from benchrig.sim.pty_port import PtyPort
from benchrig.sim.world import SimWorld


@dataclass(frozen=True)
class ScaleParams:
    """Display and dynamics of the simulated indicator."""

    rate_hz: float = 10.0
    resolution_kg: float = 0.1
    noise_n: float = 0.3
    """Standard deviation of the load-cell noise before display rounding."""
    settle_time_constant_s: float = 0.3
    capacity_kg: float = 300.0
    stable_samples: int = 3
    """ST once the display moved at most one digit over this many samples."""
    seed: int = 0


@dataclass(frozen=True)
class DisplayView:
    """The indicator's display at one moment: value, peak-hold value, resolution, settling."""

    value_kg: float
    peak_kg: float
    resolution_kg: float
    steady: bool
    peak: bool  # the person is asked for the peak-hold value

    def describe(self) -> str:
        """In words, e.g. ``10.6 kg (steps of 0.1 kg, steady)``."""
        state = "steady" if self.steady else "still moving: wait for it to settle"
        steps = f"steps of {self.resolution_kg:g} kg"
        if self.peak:
            return f"PEAK {self.peak_kg:.1f} kg (now {self.value_kg:.1f} kg; {steps}, {state})"
        return f"{self.value_kg:.1f} kg ({steps}, {state})"


class ScaleTwin:
    """Writes indicator lines for the world's cable tension on a pty; can disconnect."""

    def __init__(self, world: SimWorld | LegWorlds, params: ScaleParams | None = None) -> None:
        self.world = world
        self.params = params or ScaleParams()
        self.port = PtyPort()
        self.path = self.port.path
        self.lines_sent = 0
        self.lines_seen = 0  # display updates (sent or not)
        self.disconnect_at_s: float | None = None
        self.silent = False
        self._rng = random.Random(self.params.seed)
        self._filtered_n = 0.0
        self._history: list[float] = []
        self._display_kg = 0.0
        self._steady = False
        self._peak_kg = 0.0
        self._lock = threading.Condition()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="sim-scale", daemon=True)
        self._started = False

    def start(self) -> None:
        """Start streaming."""
        if not self._started:
            self._started = True
            self._thread.start()

    @property
    def display_kg(self) -> float:
        """What the display shows now (the operator reads this)."""
        with self._lock:
            return self._display_kg

    def display_text(self, *, peak: bool = False) -> str:
        """The display (or its peak-hold value) as an operator would type it, e.g. ``10.6 kg``."""
        with self._lock:
            shown = self._peak_kg if peak else self._display_kg
        return f"{shown:.1f} kg"

    def display(self, *, peak: bool = False) -> DisplayView:
        """What a person looking at the display sees now."""
        with self._lock:
            return DisplayView(
                self._display_kg, self._peak_kg, self.params.resolution_kg, self._steady, peak
            )

    def reset_peak(self) -> None:
        """Clear the peak-hold value (the button on the indicator), to what it shows now."""
        with self._lock:
            self._peak_kg = self._display_kg

    def wait_settled(self, updates: int, timeout_s: float) -> bool:
        """Watch the display for ``updates`` new values, then until it holds still; False if
        it did not within ``timeout_s`` (as a person reading it would)."""
        deadline = time.monotonic() + timeout_s
        with self._lock:
            target = self.lines_seen + updates
            while self.lines_seen < target or not self._steady:
                remaining = deadline - time.monotonic()
                if remaining <= 0 or self._stop.is_set():
                    return False
                self._lock.wait(min(remaining, 0.2))
        return True

    def sample(self, dt_s: float) -> bytes:
        """Advance the indicator by ``dt_s`` and return its next line."""
        p = self.params
        target = self.world.cable_tension_n()
        if p.settle_time_constant_s > 0:
            alpha = 1.0 - math.exp(-dt_s / p.settle_time_constant_s)
            self._filtered_n += (target - self._filtered_n) * alpha
        else:
            self._filtered_n = target
        noisy_kg = (self._filtered_n + self._rng.gauss(0.0, p.noise_n)) / STANDARD_GRAVITY_M_S2
        shown = round(noisy_kg / p.resolution_kg) * p.resolution_kg
        self._history = [*self._history[-(p.stable_samples - 1) :], shown]
        steady = len(self._history) >= p.stable_samples and (
            max(self._history) - min(self._history) <= p.resolution_kg * 1.01
        )
        with self._lock:
            self._display_kg = shown
            self._steady = steady
            self._peak_kg = max(self._peak_kg, shown)
            self.lines_seen += 1
            self._lock.notify_all()
        return format_scale_line(
            shown, "kg", stable=steady, overload=shown > p.capacity_kg, decimals=1
        )

    def _run(self) -> None:
        period = 1.0 / self.params.rate_hz
        while not self._stop.wait(period):
            if self.disconnect_at_s is not None and self.world.now_s() >= self.disconnect_at_s:
                self.port.hangup()
                return
            line = self.sample(period)
            if not self.silent and self.port.write(line):
                self.lines_sent += 1
            self.port.read(0)  # an indicator ignores what it is sent

    def close(self) -> None:
        """Stop the thread and close the pty (safe to call twice)."""
        self._stop.set()
        if self._started:
            self._thread.join(timeout=2.0)
        self.port.close()
