"""A small document model rendered to self-contained HTML and to Markdown.

A report is a title and a list of :class:`Section`; a section holds
paragraphs (str), :class:`Table` and :class:`Figure` blocks.  Tables are also
written as CSV and JSON beside the report.  Every file is written atomically
(temporary file in the same directory, then ``os.replace``), so a failed run
never leaves a half-written report over a good one.
"""
import base64
import csv
import html
import io
import json
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import jinja2

from ..atomic import write_atomic


@dataclass
class Table:
    """A table: ``columns`` (list of str) and ``rows`` (list of lists)."""
    key: str
    title: str
    columns: Sequence[str]
    rows: Sequence[Sequence[object]]
    note: str = ""

    def fmt(self, v: object) -> str:
        if isinstance(v, float):
            if v == 0.0:
                return "0"
            a = abs(v)
            return f"{v:.4g}" if 1e-3 <= a < 1e5 else f"{v:.3e}"
        return str(v)


@dataclass
class Figure:
    """A PNG file (name relative to the report directory) and its caption."""
    file: str
    caption: str


@dataclass
class Pre:
    """Preformatted text (a tool's own table), shown in a monospace font."""
    text: str


@dataclass
class Section:
    title: str
    blocks: Sequence[str | Table | Figure | Pre] = field(default_factory=list)


def _md_cell(text: str) -> str:
    """A Markdown table cell: its pipes escaped (``max |truth|``), on one line."""
    return text.replace("|", "\\|").replace("\n", " ")


def to_markdown(title: str, sections: Iterable[Section], meta: str = "") -> str:
    """Markdown of a report: ``# title``, the optional ``meta`` line, then one
    ``##`` heading per :class:`Section` of ``sections`` with its tables,
    figures, preformatted blocks and paragraphs in order.
    """
    out = [f"# {title}", ""]
    if meta:
        out += [meta, ""]
    for s in sections:
        out += [f"## {s.title}", ""]
        for b in s.blocks:
            if isinstance(b, Table):
                out += [f"**{b.title}**", ""]
                out.append("| " + " | ".join(_md_cell(c) for c in b.columns) + " |")
                out.append("|" + "---|" * len(b.columns))
                for r in b.rows:
                    out.append("| " + " | ".join(_md_cell(b.fmt(v)) for v in r) + " |")
                if b.note:
                    out += ["", f"*{b.note}*"]
                out.append("")
            elif isinstance(b, Figure):
                out += [f"![{b.caption}]({b.file})", "", f"*{b.caption}*", ""]
            elif isinstance(b, Pre):
                out += ["```", b.text.rstrip(), "```", ""]
            else:
                out += [str(b), ""]
    return "\n".join(out)


_HTML = jinja2.Template("""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{{ title|e }}</title>
<style>
body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:.5em 0 1.5em;font-size:.9em}
th,td{border:1px solid #ccc;padding:.25em .6em;text-align:right}
th{background:#f0f3f7}td:first-child,th:first-child{text-align:left}
figure{margin:1em 0}figcaption{font-size:.9em;color:#555}
img{max-width:100%}pre{background:#f6f8fa;padding:.6em;overflow-x:auto;font-size:.8em}.note{font-size:.85em;color:#555}
nav a{margin-right:1em}
</style></head><body>
<h1>{{ title|e }}</h1>
{% if meta %}<p class="note">{{ meta|e }}</p>{% endif %}
<nav>{% for s in sections %}<a href="#s{{ loop.index }}">{{ s.title|e }}</a>{% endfor %}</nav>
{% for s in sections %}<section id="s{{ loop.index }}"><h2>{{ s.title|e }}</h2>
{% for b in s.blocks %}{{ render(b) }}{% endfor %}</section>
{% endfor %}</body></html>
""")


def to_html(title: str, sections: Sequence[Section], directory: str, meta: str = "") -> str:
    """Self-contained HTML: figures are embedded as data URIs."""
    def render(b: str | Table | Figure | Pre) -> str:
        if isinstance(b, Table):
            h = [f'<table id="{html.escape(b.key)}"><caption>{html.escape(b.title)}</caption><tr>']
            h += [f"<th>{html.escape(c)}</th>" for c in b.columns]
            h.append("</tr>")
            for r in b.rows:
                h.append("<tr>" + "".join(f"<td>{html.escape(b.fmt(v))}</td>" for v in r) + "</tr>")
            h.append("</table>")
            if b.note:
                h.append(f'<p class="note">{html.escape(b.note)}</p>')
            return "".join(h)
        if isinstance(b, Figure):
            with open(os.path.join(directory, b.file), "rb") as fh:
                data = base64.b64encode(fh.read()).decode()
            return (f'<figure><img alt="{html.escape(b.caption)}" src="data:image/png;base64,{data}">'
                    f"<figcaption>{html.escape(b.caption)}</figcaption></figure>")
        if isinstance(b, Pre):
            return f"<pre>{html.escape(b.text)}</pre>"
        return f"<p>{html.escape(str(b))}</p>"
    return _HTML.render(title=title, sections=sections, meta=meta, render=render)


def table_csv(t: Table) -> str:
    """CSV text of :class:`Table` ``t``: a header row of its columns, then its
    rows (values unformatted).
    """
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(t.columns)
    w.writerows(t.rows)
    return buf.getvalue()


def write_report(directory: str, title: str, sections: Sequence[Section], meta: str = "") -> dict[str, Any]:
    """Write index.html, report.md and tables/<key>.csv|json into ``directory``.

    Returns
    -------
    dict: ``html`` and ``markdown`` (paths), ``tables`` (how many tables) and
    ``files`` (the path of every file written, in order)
    """
    os.makedirs(os.path.join(directory, "tables"), exist_ok=True)
    tables = [b for s in sections for b in s.blocks if isinstance(b, Table)]
    files = []
    for t in tables:
        files.append(write_atomic(os.path.join(directory, "tables", t.key + ".csv"), table_csv(t)))
        files.append(write_atomic(os.path.join(directory, "tables", t.key + ".json"),
                                  json.dumps({"title": t.title, "columns": t.columns, "rows": t.rows,
                                              "note": t.note}, indent=1, default=float)))
    md = write_atomic(os.path.join(directory, "report.md"), to_markdown(title, sections, meta))
    page = write_atomic(os.path.join(directory, "index.html"), to_html(title, sections, directory, meta))
    return {"html": page, "markdown": md, "tables": len(tables), "files": files + [md, page]}
