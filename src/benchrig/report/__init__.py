"""Pass/fail reports: measured force against the model's prediction, from MCAP logs alone.

``report_logs(paths, out_dir)`` analyses one or more run logs, judges every expectation of
their protocols and writes ``report.html``, ``report.md``, ``report.json`` and
``report.junit.xml``; ``report_for_run(log, run_dir)`` is what ``benchrig run`` calls at the
end of a run. ``build_report`` and ``write_report`` are the two halves, for tools and tests.
"""

from benchrig.report.analysis import analyse_run
from benchrig.report.api import (
    ReportResult,
    SummaryRow,
    build_report,
    report_for_run,
    report_logs,
    summary_rows,
)
from benchrig.report.render_json import to_json_dict
from benchrig.report.results import (
    SCHEMA_VERSION,
    ConfigurationResult,
    Outcome,
    RepeatResult,
    Report,
    RunReport,
)
from benchrig.report.source import read_run
from benchrig.report.stats import Summary, student_t_quantile, summarise
from benchrig.report.verdict import Tolerance, Verdict
from benchrig.report.writer import ReportPaths, write_report

__all__ = [
    "SCHEMA_VERSION",
    "ConfigurationResult",
    "Outcome",
    "RepeatResult",
    "Report",
    "ReportPaths",
    "ReportResult",
    "RunReport",
    "Summary",
    "SummaryRow",
    "Tolerance",
    "Verdict",
    "analyse_run",
    "build_report",
    "read_run",
    "report_for_run",
    "report_logs",
    "student_t_quantile",
    "summarise",
    "summary_rows",
    "to_json_dict",
    "write_report",
]
