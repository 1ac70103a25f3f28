"""Write a report's files into a folder, each atomically (temp file, fsync, ``os.replace``)."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from benchrig.errors import InputError
from benchrig.files import write_atomic
from benchrig.report.figures import FigureMaker
from benchrig.report.render_html import render_html
from benchrig.report.render_json import render_json
from benchrig.report.render_junit import render_junit
from benchrig.report.render_markdown import render_markdown
from benchrig.report.results import Report

HTML_NAME = "report.html"
MARKDOWN_NAME = "report.md"
JSON_NAME = "report.json"
JUNIT_NAME = "report.junit.xml"


@dataclass(frozen=True)
class ReportPaths:
    """Where the files of one report are."""

    folder: Path
    html: Path
    markdown: Path
    json: Path
    junit: Path

    def all(self) -> tuple[Path, ...]:
        """Every file, HTML first."""
        return (self.html, self.markdown, self.json, self.junit)


def report_paths(out_dir: str | os.PathLike[str]) -> ReportPaths:
    """Where ``write_report`` puts the files of a report written into ``out_dir``."""
    folder = Path(out_dir)
    return ReportPaths(
        folder, folder / HTML_NAME, folder / MARKDOWN_NAME, folder / JSON_NAME, folder / JUNIT_NAME
    )


def write_report(
    report: Report, out_dir: str | os.PathLike[str], maker: FigureMaker | None = None
) -> ReportPaths:
    """Render ``report`` as HTML, Markdown, JSON and JUnit XML into ``out_dir`` (created), the
    figures by ``maker`` (one whose workers draw them already: ``FigureMaker.prefetch``)."""
    folder = Path(out_dir)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise InputError(
            f"{folder}: cannot create the report folder ({err.strerror or err})"
        ) from err
    if not folder.is_dir():
        raise InputError(f"{folder}: not a folder")
    paths = report_paths(folder)
    others = (render_markdown(report), render_json(report), render_junit(report))
    contents = (render_html(report, maker or FigureMaker()), *others)  # figures drawn meanwhile
    try:
        for path, data in zip(paths.all(), contents, strict=True):
            write_atomic(path, data)
    except OSError as err:
        raise InputError(f"{folder}: cannot write the report ({err.strerror or err})") from err
    return paths
