"""Write the calibrated rig: the rig file with only the fitted values changed.

A round trip through ruamel.yaml keeps the file's comments, order and layout; the fitted torque
constants and calibration offsets go into ``motors``, their standard uncertainties (and the
fitted friction, value and u) into ``uncertainty:``, so the next plan's and report's prediction
bands use them. Lines naming the date and each log's SHA-256 follow the file's first line (its
schema comment); a previous calibration's lines are replaced. The result is loaded as a rig
before it is written (atomically): a file that would not load is never left behind.
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from datetime import UTC, datetime
from pathlib import Path

from ruamel.yaml import YAML
from ruamel.yaml.comments import CommentedMap

from benchrig.calibrate.fit import Fit
from benchrig.calibrate.samples import LogInfo
from benchrig.errors import InputError
from benchrig.files import write_atomic
from benchrig.plan import MOTORS
from benchrig.protocol import load_rig
from benchrig.report.rig_calibration import CALIBRATED_FROM_PREFIX, CALIBRATED_PREFIX


def _yaml() -> YAML:
    yaml = YAML(typ="rt")
    yaml.preserve_quotes = True
    yaml.width = 4096
    return yaml


def _flow(**items: object) -> CommentedMap:
    node = CommentedMap(items)
    node.fa.set_flow_style()
    return node


def _mapping(parent: CommentedMap, key: str, where: str) -> CommentedMap:
    node = parent.get(key)
    if node is None:
        node = CommentedMap()
        parent[key] = node
    if not isinstance(node, CommentedMap):
        raise InputError(f"{where}: {key} is not a mapping; cannot write the fitted values")
    return node


def _set_motors(doc: CommentedMap, found: Fit, where: str) -> None:
    motors = _mapping(doc, "motors", where)
    for m in MOTORS:
        motor = _mapping(motors, m, where)
        if any(p.quantity == "torque_constant" for p in found.free):
            motor["torque_constant"] = f"{found.values.torque_constant_nm_per_a[m]:.5g} N·m/A"
        if any(p.quantity == "offset" for p in found.free):
            calibration = motor.get("calibration")
            if not isinstance(calibration, CommentedMap):
                calibration = _flow(offset=None, direction=found.values.calibration[m].direction)
                motor["calibration"] = calibration
            degrees = math.degrees(found.values.calibration[m].offset_rad)
            calibration["offset"] = f"{degrees:.4f} deg"


def _u_of(found: Fit, name: str) -> float:
    index = [p.name for p in found.free].index(name)
    return float(found.u[index])


def _set_uncertainty(doc: CommentedMap, found: Fit, where: str) -> None:
    block = _mapping(doc, "uncertainty", where)
    names = {p.name: p for p in found.free}
    values = found.values
    if "torque_constant_nm_per_a" in names:
        u = _u_of(found, "torque_constant_nm_per_a") / values.torque_constant_nm_per_a["A"]
        block["torque_constant"] = f"{100 * u:.3g} %"
    elif "torque_constant_nm_per_a.A" in names:
        relative = {
            m: _u_of(found, f"torque_constant_nm_per_a.{m}") / values.torque_constant_nm_per_a[m]
            for m in MOTORS
        }
        block["torque_constant"] = _flow(**{m: f"{100 * u:.3g} %" for m, u in relative.items()})
    if "friction_nm" in names:
        block["friction"] = _flow(
            value=f"{values.friction_nm['A']:.4g} N·m", u=f"{_u_of(found, 'friction_nm'):.3g} N·m"
        )
    elif "friction_nm.A" in names:
        block["friction"] = CommentedMap(
            {
                m: _flow(
                    value=f"{values.friction_nm[m]:.4g} N·m",
                    u=f"{_u_of(found, f'friction_nm.{m}'):.3g} N·m",
                )
                for m in MOTORS
            }
        )
    if "offset_rad.A" in names:
        block["calibration_offset"] = _flow(
            **{m: f"{math.degrees(_u_of(found, f'offset_rad.{m}')):.3g} deg" for m in MOTORS}
        )


def _stamp(text: str, logs: Sequence[LogInfo], found: Fit, when: datetime) -> str:
    """The calibration's comment lines after the first line (when it is a comment)."""
    lines = [
        line
        for line in text.splitlines(keepends=True)
        if not line.startswith((CALIBRATED_PREFIX, CALIBRATED_FROM_PREFIX))
    ]
    fitted = ", ".join(p.name for p in found.free)
    stamp = [
        f"{CALIBRATED_PREFIX}benchrig calibrate {when.strftime('%Y-%m-%dT%H:%M:%SZ')}: "
        f"{fitted} fitted\n"
    ]
    stamp += [f"{CALIBRATED_FROM_PREFIX}sha256 {log.sha256} {log.path}\n" for log in logs]
    head = 1 if lines and lines[0].startswith("#") else 0
    return "".join(lines[:head] + stamp + lines[head:])


def calibrated_rig_text(
    rig_text: str, found: Fit, logs: Sequence[LogInfo], where: str, when: datetime | None = None
) -> str:
    """The rig file ``rig_text`` with the fit's values written in."""
    yaml = _yaml()
    doc = yaml.load(rig_text)
    if not isinstance(doc, CommentedMap):
        raise InputError(f"{where}: not a rig file (a mapping at the top)")
    _set_motors(doc, found, where)
    _set_uncertainty(doc, found, where)
    out = io.StringIO()
    yaml.dump(doc, out)
    return _stamp(out.getvalue(), logs, found, when or datetime.now(UTC))


def write_rig(out: Path, text: str, where: str) -> str:
    """Write the calibrated rig ``text`` (made from ``where``) to ``out`` once it loads as a
    rig; returns it."""
    load_rig(out, text.encode("utf-8"))  # RigError (exit 2) names the field if it would not load
    write_atomic(out, text.encode("utf-8"))
    return text
