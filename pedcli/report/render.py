"""Render a report document as Markdown (figures beside it) and as one self-contained HTML page
(figures embedded as base64 PNGs; no external resources)."""

from __future__ import annotations

import base64
import html
import re

from pedcli.report.document import Document, Figure, Table, Text

CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;max-width:1100px;
margin:2em auto;padding:0 1em;color:#222;line-height:1.45}
h1{border-bottom:2px solid #444}h2{border-bottom:1px solid #bbb;margin-top:2em}
table{border-collapse:collapse;margin:.6em 0;font-size:.88em}
th,td{border:1px solid #ccc;padding:3px 7px;text-align:right;vertical-align:top}
th{background:#eee}td:first-child,th:first-child{text-align:left}
.paper{background:#f3f7ff;color:#345}
.protocol{font-size:.85em;color:#555;margin:.2em 0 .1em}
.note{font-size:.85em;color:#555}
figure{margin:1em 0}figure img{max-width:100%;border:1px solid #ddd}
figcaption{font-size:.9em;color:#333}
.missing{color:#a33}
code{font-size:.85em;word-break:break-all}
"""


def _md_cell(s: str) -> str:
    return s.replace("|", "\\|").replace("\n", " ")


def to_markdown(doc: Document, figure_names: dict[str, str]) -> str:
    """Markdown text; ``figure_names`` maps a figure's source path to its file beside the report."""
    out = [f"# {doc.title}", ""]
    out += [*doc.intro, ""]
    out.append("## Contents")
    out += [f"- {s.title}" for s in doc.sections]
    out.append("")
    for sec in doc.sections:
        out += [f"## {sec.title}", ""]
        for b in sec.blocks:
            if isinstance(b, Text):
                out += [b.text, ""]
            elif isinstance(b, Table):
                out += [f"### {b.title}", ""]
                if b.protocol:
                    out += [f"Protocol: {b.protocol}", ""]
                if b.rows:
                    out.append("| " + " | ".join(_md_cell(c) for c in b.columns) + " |")
                    out.append("|" + "|".join("---" for _ in b.columns) + "|")
                    out += ["| " + " | ".join(_md_cell(c) for c in r) + " |" for r in b.rows]
                else:
                    out.append("*(no rows)*")
                out.append("")
                if b.note:
                    out += [f"*{b.note}*", ""]
            elif isinstance(b, Figure):
                out += [f"### {b.title}", "",
                        f"![{b.title}]({figure_names[str(b.path)]})", "", b.caption, ""]
                if b.protocol:
                    out += [f"Protocol: {b.protocol}", ""]
    return "\n".join(out).rstrip() + "\n"


def _inline(text: str) -> str:
    """Escape, then the two bits of Markdown the report's texts use: **bold** and *italic*."""
    t = html.escape(text)
    t = re.sub(r"\*\*(.+?)\*\*", r"<strong>\1</strong>", t)
    return re.sub(r"\*(.+?)\*", r"<em>\1</em>", t)


def to_html(doc: Document, images: dict[str, bytes]) -> str:
    """One HTML page; ``images`` maps a figure's source path to its PNG bytes."""
    e = html.escape
    parts = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
             f"<title>{e(doc.title)}</title>", f"<style>{CSS}</style></head><body>",
             f"<h1>{e(doc.title)}</h1>"]
    parts += [f"<p>{_inline(p)}</p>" for p in doc.intro]
    parts.append("<nav><ul>" + "".join(
        f'<li><a href="#s{i}">{e(s.title)}</a></li>' for i, s in enumerate(doc.sections))
        + "</ul></nav>")
    for i, sec in enumerate(doc.sections):
        parts.append(f'<h2 id="s{i}">{e(sec.title)}</h2>')
        for b in sec.blocks:
            if isinstance(b, Text):
                cls = ' class="missing"' if "not produced" in b.text else ""
                parts.append(f"<p{cls}>{_inline(b.text)}</p>")
            elif isinstance(b, Table):
                parts.append(f"<h3>{e(b.title)}</h3>")
                if b.protocol:
                    parts.append(f'<p class="protocol"><b>Protocol:</b> {e(b.protocol)}</p>')
                paper_cols = {j for j, c in enumerate(b.columns) if c.startswith("paper")}
                head = "".join(f'<th{" class=paper" if j in paper_cols else ""}>{e(c)}</th>'
                               for j, c in enumerate(b.columns))
                body = "".join(
                    "<tr>" + "".join(
                        f'<td{" class=paper" if j in paper_cols else ""}>{e(c)}</td>'
                        for j, c in enumerate(r)) + "</tr>" for r in b.rows)
                parts.append(f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody>"
                             "</table>" if b.rows else "<p><em>(no rows)</em></p>")
                if b.note:
                    parts.append(f'<p class="note">{_inline(b.note)}</p>')
            elif isinstance(b, Figure):
                data = base64.b64encode(images[str(b.path)]).decode("ascii")
                proto = f'<br><span class="protocol">Protocol: {e(b.protocol)}</span>' \
                    if b.protocol else ""
                parts.append(f"<h3>{e(b.title)}</h3><figure>"
                             f'<img alt="{e(b.title)}" src="data:image/png;base64,{data}">'
                             f"<figcaption>{e(b.caption)}{proto}</figcaption></figure>")
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"
