"""Benchmark of ``benchrig calibrate``'s fit, and the honesty of its intervals.

Figures (``python benchmarks/run.py --only calibrate``), on synthetic runs of the design of
``protocols/calibrate.yaml`` (three geometries, its two poses, 0.25/0.5/0.75/1 A, 3 repeats of 3
readings; ``tests/calibrate/calib_synth.py``: the real model, the twin scale's 0.3 N noise and
0.1 kg display) on a bench with a 10 % weak torque constant, 0.05 N·m of friction and offsets
of +0.5° (A) and -0.3° (D):
- ``model_evaluation_s``: one prediction of every sample (the baseline);
- ``fit_default_s``, ``fit_all_s``: one fit of the torque constant and friction, and of those
  and both offsets, with ``fit_all_vs_evaluation_ratio``;
- ``coverage.NAME``: how often each parameter's 95 % interval held the truth over ``seeds``
  runs, and ``u_over_scatter.NAME``: the stated u over the estimates' standard deviation.
"""

from __future__ import annotations

import sys
import timeit
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "calibrate"))

import calib_synth as syn

from benchrig.calibrate import BenchValues, FitRequest, fit
from benchrig.calibrate.residuals import predicted_n

TRUE = syn.truth(kt=0.702, friction=0.05, offset_a_deg=0.5, offset_d_deg=-0.3)
ALL = FitRequest(("torque_constant", "friction", "offset"))


def run(quick: bool = False) -> dict[str, object]:
    seeds = 40 if quick else 200
    samples = syn.samples(TRUE, seed=0)
    start = BenchValues.of_rig(samples.motors, samples.budget)
    evaluation = min(timeit.repeat(lambda: predicted_n(samples, start), number=10, repeat=3)) / 10
    default = min(timeit.repeat(lambda: fit(samples, FitRequest(), start), number=1, repeat=3))
    full = min(timeit.repeat(lambda: fit(samples, ALL, start), number=1, repeat=3))
    fits = [fit(s, ALL, start) for s in (syn.samples(TRUE, seed=k) for k in range(seeds))]
    truth = TRUE.vector(fits[0].free)
    estimates = np.array([f.theta for f in fits])
    stated = np.array([f.u for f in fits]).mean(axis=0)
    figures: dict[str, object] = {
        "samples": len(samples),
        "seeds": seeds,
        "model_evaluation_s": evaluation,
        "fit_default_s": default,
        "fit_all_s": full,
        "fit_all_vs_evaluation_ratio": full / evaluation,
    }
    for j, p in enumerate(fits[0].free):
        inside = [f.ci95[j][0] <= truth[j] <= f.ci95[j][1] for f in fits]
        figures[f"coverage.{p.name}"] = float(np.mean(inside))
        figures[f"u_over_scatter.{p.name}"] = float(stated[j] / estimates[:, j].std(ddof=1))
    return figures


if __name__ == "__main__":
    for key, value in run().items():
        print(f"{key}: {value}")
