"""The self-contained HTML report: one file, figures inlined as base64 PNG, no scripts, no network.

Templates live in ``reports/templates/`` (found through
:func:`snap_behav.resources.resource_dir`). Autoescaping is on for every value, so a participant id
such as ``<script>alert(1)</script>`` appears as text. A Content-Security-Policy meta tag forbids
scripts and every external load, so even a template bug could not fetch anything.
"""

from __future__ import annotations

import base64
from pathlib import Path

from jinja2 import Environment, FileSystemLoader, StrictUndefined

from snap_behav.io.safe import write_text_atomic
from snap_behav.report.content import Report, format_cell, is_number
from snap_behav.resources import resource_dir

TEMPLATE = "report.html.j2"


def environment() -> Environment:
    """The Jinja2 environment of the report templates (autoescape on for every template)."""
    env = Environment(
        loader=FileSystemLoader(str(resource_dir("templates"))),
        autoescape=True,
        undefined=StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
    )
    env.filters["cell"] = format_cell
    env.tests["number_like"] = is_number
    return env


def render_html(report: Report) -> str:
    """Render ``report`` to one HTML document (a string)."""
    figures = [
        {"key": f.key, "title": f.title, "caption": f.caption,
         "data": base64.b64encode(Path(f.path).read_bytes()).decode("ascii")}
        for f in report.figures
    ]
    manifest = report.manifest.to_dict()
    return environment().get_template(TEMPLATE).render(
        report=report, manifest=manifest, figures=figures)


def write_html(report: Report, path: str | Path) -> Path:
    """Render and write the HTML report atomically."""
    return write_text_atomic(path, render_html(report))
