"""Render a report document as Markdown (figures beside it) and as one self-contained HTML page
(figures embedded as base64 PNGs; no external resources, no scripts).

The page reads on a phone as on a desktop: a viewport meta tag; every table inside its own
horizontally scrolling container (a wide table scrolls, the page does not); text cells
left-aligned and numeric ones right-aligned; long words (paths, hashes) in running text
wrap; the long Data and Provenance sections folded (``<details>``); each figure's alt text
says what it shows. Numbers are shown as the document formats them, except that a column of
counts (whole numbers written with decimals, "40.000", one of them at least 2; each value of
a key/value table on its own) shows them as integers ("40"), in both renderings.
"""

from __future__ import annotations

import base64
import html
import re

from pedcli.report.blocks import Document, Figure, Section, Table, Text

FOLDED_SECTIONS = ("Data", "Provenance")  # section titles starting so are folded in HTML

CSS = """
*{box-sizing:border-box}
html{-webkit-text-size-adjust:100%;text-size-adjust:100%}
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;max-width:1100px;
margin:0 auto;padding:1em;color:#222;line-height:1.45;overflow-wrap:anywhere}
h1{border-bottom:2px solid #444;font-size:1.7em}
h2{border-bottom:1px solid #bbb;margin-top:2em;font-size:1.35em}
h3{font-size:1.08em}
.scroll{overflow-x:auto;max-width:100%;margin:.6em 0}
table{border-collapse:collapse;font-size:.88em}
th,td{border:1px solid #ccc;padding:3px 7px;text-align:left;vertical-align:top;
overflow-wrap:normal}
th{background:#eee}
.num{text-align:right;font-variant-numeric:tabular-nums;white-space:nowrap}
.paper{background:#f3f7ff;color:#345}
.protocol{font-size:.85em;color:#555;margin:.2em 0 .1em}
.note{font-size:.85em;color:#555}
figure{margin:1em 0}figure img{max-width:100%;height:auto;border:1px solid #ddd}
figcaption{font-size:.9em;color:#333}
details{margin-top:2em}summary{cursor:pointer}
summary h2{display:inline;border:0;margin:0}
.missing{color:#a33}
code{font-size:.85em;word-break:break-all}
.opt{white-space:nowrap}
"""

_WHOLE = re.compile(r"^(-?\d+)\.0+$")
_NUMERIC = re.compile(r"^[+\-−]?(\d|\.\d)[\d.,eE+\-−±%\[\]() ]*$")
_MISSING = ("–", "")


def _counts(cells: list[str]) -> bool:
    """Whole numbers written with decimals, at least one of them 2 or more: counts and
    settings ("40.000", "20.000"); a lone "0.000" or "1.000" may be a share or a score."""
    found = [m.group(1) for c in cells if (m := _WHOLE.match(c))]
    return bool(cells) and len(found) == len(cells) and any(abs(int(v)) >= 2 for v in found)


def _integer(cell: str) -> str:
    m = _WHOLE.match(cell)
    return m.group(1) if m else cell


def display_rows(table: Table) -> list[list[str]]:
    """The table's rows as shown: in a column of counts (see :func:`_counts`; each value on
    its own in a key/value table) whole numbers written with decimals become integers."""
    rows = [list(r) for r in table.rows]
    if table.columns == ["key", "value"]:
        return [[k, _integer(v) if _counts([v]) else v] for k, v in rows]
    for j in range(len(table.columns)):
        if _counts([r[j] for r in rows if j < len(r) and r[j] not in _MISSING]):
            for r in rows:
                if j < len(r):
                    r[j] = _integer(r[j])
    return rows


def _md_cell(s: str) -> str:
    return s.replace("|", "\\|").replace("\n", " ")


def _alt(fig: Figure) -> str:
    """What the figure shows, in words: its title and caption (no Markdown marks)."""
    text = f"{fig.title}: {fig.caption}" if fig.caption else fig.title
    return re.sub(r"[*_`]", "", text).replace("[", "(").replace("]", ")")


def _md_table(b: Table) -> list[str]:
    out = [f"### {b.title}", ""]
    if b.protocol:
        out += [f"Protocol: {b.protocol}", ""]
    if b.rows:
        out.append("| " + " | ".join(_md_cell(c) for c in b.columns) + " |")
        out.append("|" + "|".join("---" for _ in b.columns) + "|")
        out += ["| " + " | ".join(_md_cell(c) for c in r) + " |" for r in display_rows(b)]
    else:
        out.append("*(no rows)*")
    out.append("")
    if b.note:
        out += [f"*{b.note}*", ""]
    return out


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
                out += _md_table(b)
            elif isinstance(b, Figure):
                out += [f"### {b.title}", "",
                        f"![{_alt(b)}]({figure_names[str(b.path)]})", "", b.caption, ""]
                if b.protocol:
                    out += [f"Protocol: {b.protocol}", ""]
    return "\n".join(out).rstrip() + "\n"


def _inline(text: str) -> str:
    """Escape, then the two bits of Markdown the report's texts use: **bold** and *italic*;
    an option (``--real``) is kept on one line."""
    t = html.escape(text)
    t = re.sub(r"\*\*(.+?)\*\*", r"<strong>\1</strong>", t)
    t = re.sub(r"\*(.+?)\*", r"<em>\1</em>", t)
    return re.sub(r"(?<![\w-])(--[a-z][a-z-]*)", r'<span class="opt">\1</span>', t)


def _is_number(cell: str) -> bool:
    return bool(_NUMERIC.match(cell))


def _html_table(b: Table) -> list[str]:
    e = html.escape
    parts = [f"<h3>{e(b.title)}</h3>"]
    if b.protocol:
        parts.append(f'<p class="protocol"><b>Protocol:</b> {e(b.protocol)}</p>')
    if not b.rows:
        return [*parts, "<p><em>(no rows)</em></p>"]
    rows = display_rows(b)
    numeric = []
    for j in range(len(b.columns)):
        col = [r[j] for r in rows if j < len(r) and r[j] not in _MISSING]
        numeric.append(bool(col) and all(_is_number(c) for c in col))

    def cls(j: int, cell: str | None) -> str:
        names = (["paper"] if b.columns[j].startswith("paper") else []) + (
            ["num"] if numeric[j] or (cell is not None and _is_number(cell)) else [])
        return f' class="{" ".join(names)}"' if names else ""

    head = "".join(f"<th{cls(j, None)}>{e(c)}</th>" for j, c in enumerate(b.columns))
    body = "".join("<tr>" + "".join(f"<td{cls(j, c)}>{e(c)}</td>" for j, c in enumerate(r))
                   + "</tr>" for r in rows)
    parts.append(f'<div class="scroll"><table><thead><tr>{head}</tr></thead>'
                 f"<tbody>{body}</tbody></table></div>")
    if b.note:
        parts.append(f'<p class="note">{_inline(b.note)}</p>')
    return parts


def _html_figure(b: Figure, images: dict[str, bytes]) -> str:
    e = html.escape
    data = base64.b64encode(images[str(b.path)]).decode("ascii")
    proto = f'<br><span class="protocol">Protocol: {e(b.protocol)}</span>' if b.protocol else ""
    return (f"<h3>{e(b.title)}</h3><figure>"
            f'<img alt="{e(_alt(b))}" src="data:image/png;base64,{data}">'
            f"<figcaption>{e(b.caption)}{proto}</figcaption></figure>")


def _html_section(i: int, sec: Section, images: dict[str, bytes]) -> list[str]:
    parts: list[str] = []
    for b in sec.blocks:
        if isinstance(b, Text):
            cls = ' class="missing"' if "not produced" in b.text else ""
            parts.append(f"<p{cls}>{_inline(b.text)}</p>")
        elif isinstance(b, Table):
            parts += _html_table(b)
        elif isinstance(b, Figure):
            parts.append(_html_figure(b, images))
    title = html.escape(sec.title)
    if sec.title.startswith(FOLDED_SECTIONS):
        return [f'<details id="s{i}"><summary><h2>{title}</h2></summary>', *parts,
                "</details>"]
    return [f'<h2 id="s{i}">{title}</h2>', *parts]


def to_html(doc: Document, images: dict[str, bytes]) -> str:
    """One HTML page; ``images`` maps a figure's source path to its PNG bytes."""
    e = html.escape
    parts = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
             '<meta name="viewport" content="width=device-width, initial-scale=1">',
             f"<title>{e(doc.title)}</title>", f"<style>{CSS}</style></head><body>",
             f"<h1>{e(doc.title)}</h1>"]
    parts += [f"<p>{_inline(p)}</p>" for p in doc.intro]
    parts.append("<nav><ul>" + "".join(
        f'<li><a href="#s{i}">{e(s.title)}</a></li>' for i, s in enumerate(doc.sections))
        + "</ul></nav>")
    for i, sec in enumerate(doc.sections):
        parts += _html_section(i, sec, images)
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"
