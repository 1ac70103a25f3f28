"""Benchmark of the report's uncertainty of a prediction, per configuration.

Figures (``python benchmarks/run.py --only uncertainty``), on the reported motor states of the
baseline of ``fixtures/logs/quick_pull_pass.mcap`` (thinned as the report thins them):
- ``states_linear``, ``states_monte_carlo``: how many states each method evaluates;
- ``linear_s`` and ``monte_carlo_s``: one configuration's u_p by each method (the rig's default
  budget), and ``monte_carlo_vs_linear_ratio``;
- ``analyse_s``: the whole ``build_report`` of that log (linear), and ``linear_share_of_analyse``;
- ``relative_difference_of_u``: |u_MC - u_lin| / u_lin, each on its own thinned states (the
  methods must agree within 10 %).
"""

from __future__ import annotations

import timeit
from pathlib import Path
from typing import Any

from benchrig.plan import PlanUncertainty
from benchrig.report import build_report, read_run
from benchrig.report.gather import read_tables
from benchrig.report.predict import pair_states
from benchrig.report.uncertainty import configuration_state, prediction_uncertainty, states_max

LOG = Path(__file__).resolve().parents[1] / "fixtures" / "logs" / "quick_pull_pass.mcap"


def _best(repeats: int, work: Any) -> float:
    """The fastest of ``repeats`` runs of ``work``, s."""
    return min(timeit.repeat(work, number=1, repeat=repeats))


def run(quick: bool = False) -> dict[str, object]:
    repeats = 1 if quick else 3
    source = read_run(LOG)
    tables = read_tables(source)
    config = source.configurations[0]
    windows = [
        e
        for s in source.steps
        if s.kind == "sample_scale" and s.configuration == config.name
        if (e := source.events.get(s.index)) is not None and e.start_ns and e.end_ns
    ]
    samples = [pair_states(tables.motors, w.start_ns, w.end_ns) for w in windows]
    linear = PlanUncertainty()
    monte_carlo = PlanUncertainty(method="monte-carlo")
    lin_state, mc_state = (
        configuration_state(
            config.name,
            config.lengths,
            source.motors,
            source.scale_sign,
            "down",
            samples,
            states_max(budget),
        )
        for budget in (linear, monte_carlo)
    )
    assert lin_state is not None
    assert mc_state is not None
    linear_s = _best(repeats, lambda: prediction_uncertainty(lin_state, linear))
    mc_s = _best(1 if quick else 2, lambda: prediction_uncertainty(mc_state, monte_carlo))
    u_lin = prediction_uncertainty(lin_state, linear).u_n
    u_mc = prediction_uncertainty(mc_state, monte_carlo).u_n
    analyse_s = _best(repeats, lambda: build_report([LOG]))
    return {
        "states_linear": len(lin_state.motors["A"].position_rad),  # type: ignore[arg-type]
        "states_monte_carlo": len(mc_state.motors["A"].position_rad),  # type: ignore[arg-type]
        "linear_s": round(linear_s, 4),
        "monte_carlo_s": round(mc_s, 3),
        "monte_carlo_vs_linear_ratio": round(mc_s / linear_s, 1),
        "analyse_s": round(analyse_s, 3),
        "linear_share_of_analyse": round(linear_s * len(source.configurations) / analyse_s, 3),
        "relative_difference_of_u": round(abs(u_mc - u_lin) / u_lin, 4),
    }
