"""Whether a run used a calibrated rig: ``benchrig calibrate --write-rig`` stamps the rig file it
writes with comment lines (its date and each log's SHA-256), which the log keeps byte for byte
in its ``rig.yaml`` attachment; the report reads them back and says so, with the rig's SHA-256.
"""

from __future__ import annotations

from dataclasses import dataclass

from benchrig.report.source import RunSource

#: The comment lines of a calibrated rig (written by ``benchrig.calibrate.rig_writer``).
CALIBRATED_PREFIX = "# calibrated: "
CALIBRATED_FROM_PREFIX = "# calibrated-from: "


@dataclass(frozen=True)
class RigCalibration:
    """A calibrated rig: its SHA-256, what the calibration says of itself, the logs fitted."""

    rig_sha256: str
    stamp: str  # e.g. "benchrig calibrate 2026-12-16T00:27:20Z: ... fitted"
    fitted_from: tuple[tuple[str, str], ...]  # (sha256, path) of each log

    def words(self) -> str:
        """One line for people."""
        logs = ", ".join(f"{path} (sha256 {sha})" for sha, path in self.fitted_from)
        return f"calibrated rig (sha256 {self.rig_sha256}): {self.stamp}; fitted from {logs}"


def rig_calibration(source: RunSource) -> RigCalibration | None:
    """The calibration stamp of the log's rig file, or None when it is not a calibrated rig."""
    attachment = source.log.attachments.get("rig.yaml")
    if attachment is None:
        return None
    stamp, logs = None, []
    for line in attachment.data.decode("utf-8", errors="replace").splitlines():
        if line.startswith(CALIBRATED_PREFIX):
            stamp = line.removeprefix(CALIBRATED_PREFIX).strip()
        elif line.startswith(CALIBRATED_FROM_PREFIX):
            words = line.removeprefix(CALIBRATED_FROM_PREFIX).split(maxsplit=2)
            if len(words) == 3 and words[0] == "sha256":
                logs.append((words[1], words[2]))
    if stamp is None:
        return None
    rig_sha = str(source.log.metadata.get("benchrig", {}).get("rig_sha256", ""))
    return RigCalibration(rig_sha, stamp, tuple(logs))
