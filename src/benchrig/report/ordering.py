"""The order of the configurations by force, and whether the published order is reproduced.

The paper's central result is an order (baseline < retracted-BC < elongated-N); the report says
in words whether the prediction (at the stance end the protocol chose, and at the other end)
and the measurement put the configurations in the published order.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from benchrig.report.results import ConfigurationResult, Ordering


def _order(
    configs: Sequence[ConfigurationResult], value: Callable[[ConfigurationResult], float | None]
) -> tuple[str, ...]:
    """Names of the configurations with a value, in increasing value."""
    valued = [(v, c.name) for c in configs if (v := value(c)) is not None]
    return tuple(name for _, name in sorted(valued, key=lambda item: item[0]))


def _reproduces(order: tuple[str, ...], published: tuple[str, ...]) -> bool | None:
    """The published order restricted to what ``order`` has; None when either lacks one."""
    if len(published) < 2:
        return None
    kept = tuple(name for name in order if name in published)
    if len(kept) != len(published):
        return None
    return kept == published


def _other_end(config: ConfigurationResult) -> float | None:
    found = config.comparison.other_end
    return found.value if found is not None else None


def _phrase(what: str, order: tuple[str, ...], verdict: bool | None) -> str:
    chain = " < ".join(order) if order else "no values"
    if verdict is None:
        return f"{what} cannot be compared ({chain})"
    return f"{what} {'reproduces' if verdict else 'does not reproduce'} it ({chain})"


def _ends(configs: Sequence[ConfigurationResult]) -> tuple[str, str]:
    """Names of the chosen and the other stance end, e.g. ("+x", "-x")."""
    stance = next((c.pose.stance for c in configs if c.pose and c.pose.stance), None)
    chosen = stance.direction if stance is not None and stance.direction else None
    if chosen is None:
        return "chosen", "other"
    return chosen, "-x" if chosen == "+x" else "+x"


def ordering(configs: Sequence[ConfigurationResult]) -> Ordering | None:
    """The orders and their agreement with the published one (None: fewer than two
    configurations, or no pull test)."""
    pulled = [c for c in configs if c.measured.mean is not None or c.predicted.mean is not None]
    if len(configs) < 2 or not pulled:
        return None
    published = _order(configs, lambda c: c.published_force_n)
    predicted = _order(configs, lambda c: c.predicted.mean)
    other_end = _order(configs, _other_end)
    measured = _order(configs, lambda c: c.measured.mean)
    by_prediction = _reproduces(predicted, published)
    by_measurement = _reproduces(measured, published)
    at_other_end = _reproduces(other_end, published)
    chosen, other = _ends(configs)
    if len(published) < 2:
        words = "No published forces to order: predicted " + " < ".join(predicted or ("-",))
    else:
        parts = [
            _phrase(f"the prediction at the stance's {chosen} end", predicted, by_prediction),
            _phrase(f"the prediction at its {other} end", other_end, at_other_end),
            _phrase("the measurement", measured, by_measurement),
        ]
        words = f"The published order {' < '.join(published)}: " + "; ".join(parts) + "."
    return Ordering(
        published=published,
        predicted=predicted,
        predicted_other_end=other_end,
        measured=measured,
        reproduced_by_prediction=by_prediction,
        reproduced_by_measurement=by_measurement,
        reproduced_at_other_end=at_other_end,
        words=words,
    )
