"""Text from plugins (names, parameters, errors) made inert in the Markdown report.

Markdown passes raw HTML through, so a setting such as ``spawns:pid_file=<img src=x onerror=...>``
would be markup in ``report.md`` (and in whatever renders it). Every such text goes through
:func:`markdown_text` (and :func:`markdown_cell` in a pipe table).
"""

from __future__ import annotations

import html


def markdown_text(text: object) -> str:
    """``text`` with ``&``, ``<`` and ``>`` as HTML entities: shown as written, never markup."""
    return html.escape(str(text), quote=False)


def markdown_cell(text: object) -> str:
    """:func:`markdown_text` for a pipe-table cell: ``|`` escaped too, line breaks as spaces."""
    return markdown_text(text).replace("|", "\\|").replace("\r", " ").replace("\n", " ")
