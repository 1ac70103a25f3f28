"""The plan as rich tables and as JSON (for `benchrig validate` and `benchrig run --dry-run`)."""

from __future__ import annotations

from typing import Any

from rich.table import Table

from benchrig.plan import (
    Plan,
    PlannedConfiguration,
    PlanStep,
    PoseStep,
    RampCurrentStep,
    SampleScaleStep,
    planned_poses,
    sensitivity_warnings,
)


def _lengths_cm(values: dict[str, float]) -> str:
    return " ".join(f"{k}{v * 100:g}" for k, v in values.items())


def _judged_by(plan: Plan, config: PlannedConfiguration) -> str:
    """What the report will judge: the pull test's tolerance where the scale is sampled, the
    walking checks asked for, or nothing."""
    parts = []
    if any(isinstance(s, SampleScaleStep) for s in plan.steps if s.configuration == config.name):
        parts.append(_criterion(config))
    if config.walking is not None:
        parts.append("walking: " + ", ".join(config.walking.asked()))
    return "; ".join(parts) or "nothing"


def configurations_table(plan: Plan) -> Table:
    """One row per configuration: lengths, how the bench gets there, what is judged."""
    table = Table(title=f"{plan.protocol} on {plan.rig}: configurations", title_justify="left")
    for column in ("configuration", "lengths (cm)", "axes (mm)", "by hand", "judged by"):
        table.add_column(column)
    for config in plan.configurations:
        axes = " ".join(f"{k}→{v:.1f}" for k, v in config.axis_moves_mm.items()) or "-"
        by_hand = _lengths_cm(config.prompt_changes) or "-"
        judged = _judged_by(plan, config)
        table.add_row(config.name, _lengths_cm(config.lengths.as_dict()), axes, by_hand, judged)
    return table


def _criterion(config: PlannedConfiguration) -> str:
    if config.criterion == "en":
        return "|E_n| ≤ 1 (k = 2)"
    return f"±max({config.tolerance_abs_n:g} N, {config.tolerance_rel * 100:g} %)"


def _detail(step: PlanStep) -> str:
    """The step's label, with a pose's condition number and a ramp's predicted pull."""
    match step:
        case PoseStep():
            pose = step.params.pose
            text = f"{step.label}, κ {pose.condition_number:.1f}"
            if pose.sensitivity_per_mm is not None:
                text += f", {pose.sensitivity_per_mm * 100:.1f} %/mm"
            return text
        case RampCurrentStep() if any(step.params.current_a.values()):
            text = f"{step.label} → {step.params.predicted_scale_n:.1f} N"
            if step.params.predicted_scale_u_n is not None:
                text += f" (u {step.params.predicted_scale_u_n:.1f} N)"
            return text
    return step.label


def steps_table(plan: Plan, compact: bool = True) -> Table:
    """One row per step (repeats after the first folded when ``compact``)."""
    table = Table(
        title=f"plan: {len(plan.steps)} steps, about {plan.duration_s:.0f} s", title_justify="left"
    )
    columns = ("#", "configuration", "rep", "step", "detail", "est. s", "line")
    for column in columns:
        table.add_column(
            column,
            justify="right" if column in {"#", "est. s", "line"} else "left",
            overflow="fold",
        )
    folded = 0
    for step in plan.steps:
        if compact and step.repeat not in (None, 0):
            folded += 1
            continue
        repeat = "" if step.repeat is None else str(step.repeat + 1)
        line = step.position.rsplit(":", 2)[-2]
        table.add_row(
            str(step.index),
            step.configuration,
            repeat,
            step.kind,
            _detail(step),
            f"{step.duration_s:.1f}",
            line,
        )
    if folded:
        table.caption = f"{folded} steps of later repeats not shown (same as repeat 1)"
    return table


def plan_json(plan: Plan) -> dict[str, Any]:
    """``benchrig validate --json``: the plan as plan.json has it (``estimated_duration_s``
    included), every planned pose with its prediction, uncertainty and sensitivity, and the
    warnings."""
    data = plan.to_json_dict()
    data["poses"] = [pose.model_dump(mode="json") for pose in planned_poses(plan)]
    data["warnings"] = sensitivity_warnings(plan)
    return data
