"""The report as Markdown (GitHub-flavoured: pipe tables, image links)."""

from __future__ import annotations

from shrecbench.core.bench.report.confidence import interval_text
from shrecbench.core.bench.report.content import Report
from shrecbench.core.bench.report.tables import markdown_table


def render_markdown(report: Report, intervals: bool = False) -> str:
    """The whole report as one Markdown document (``intervals``: cells as ``value [low, high]``)."""
    lines = [f"# {report.title}", ""]
    lines += [f"- **{label}:** {value}" for label, value in report.facts]
    for section in report.sections:
        lines += ["", f"## {section.title}", ""]
        for table in section.tables:
            shown = (interval_text(table.frame, table.low, table.high, table.decimals)
                     if intervals and table.low is not None and table.high is not None else table.frame)
            lines += [f"### {table.setting}", "", markdown_table(shown, table.decimals), "", f"*{table.caption}*", ""]
        if section.winners is not None:
            lines += ["### Winners", "", markdown_table(section.winners.frame), "", f"*{section.winners.caption}*", ""]
        if section.plot:
            lines += [f"![{section.title}: metric against strength]({section.plot})", ""]
        for setting, image in section.renderings:
            lines += [f"![{setting}: detected points on the null shape and transformed shapes]({image})", ""]
    if len(report.failures):
        lines += ["## Failures", "", "| shape | setting | error |", "|---|---|---|"]
        for row in report.failures.itertuples():
            lines.append(f"| {row.shape} | {row.setting} | {str(row.error).replace('|', '/')} |")
    return "\n".join(lines).rstrip() + "\n"
