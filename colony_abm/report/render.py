"""Rendering a report: Markdown with PNG files beside it, and one self-contained HTML file.

The HTML embeds every figure as a base64 PNG and its own stylesheet, so it
opens offline in any browser.
"""

from __future__ import annotations

import base64
import html
import io
from pathlib import Path

import pandas as pd

from colony_abm.report.base import Figure, Section
from colony_abm.report.format import format_p, is_p_column

CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;max-width:1100px;margin:2em auto;
padding:0 1em;color:#222;line-height:1.45}
h1{border-bottom:2px solid #2e86c1;padding-bottom:.2em}h2{margin-top:1.8em;color:#1f4e79}
table{border-collapse:collapse;margin:.8em 0;font-size:.85em}th,td{border:1px solid #ccc;padding:3px 7px}
th{background:#eef4fa}figure{margin:1em 0}figure img{max-width:100%;border:1px solid #ddd}
figcaption{font-size:.85em;color:#555}.supported{background:#d5f5e3}.not-supported{background:#fadbd8}
.inconclusive{background:#fcf3cf}.not-tested{background:#eeeeee}code{background:#f4f4f4;padding:0 3px}
"""


APPENDICES = "Appendices"


def ordered(sections: list[Section]) -> list[Section]:
    """The main body's sections first, then the appendices, each in the recipe's order."""
    return [s for s in sections if not s.appendix] + [s for s in sections if s.appendix]


def first_appendix(sections: list[Section]) -> Section | None:
    return next((s for s in sections if s.appendix), None)


def png(fig: Figure) -> bytes:
    """The figure as the report's PNG."""
    buffer = io.BytesIO()
    fig.figure.savefig(buffer, format="png", dpi=110, bbox_inches="tight")
    return buffer.getvalue()


def markdown(title: str, sections: list[Section], folder: Path, images: dict[str, bytes]) -> str:
    """The report as Markdown; figures are written as PNG files into ``folder``."""
    out = [f"# {title}", ""]
    for section in ordered(sections):
        if section.appendix and section is first_appendix(sections):
            out += [f"# {APPENDICES}", ""]
        out += [f"## {section.title}", "", section.text, ""]
        for caption, table in section.tables:
            out += [f"**{caption}**", "", _md_table(table), ""]
        for fig in section.figures:
            (folder / f"{fig.name}.png").write_bytes(images[fig.name])
            out += [f"![{fig.caption}]({fig.name}.png)", "", f"*{fig.caption}*", ""]
    return "\n".join(out)


def _md_table(table: pd.DataFrame) -> str:
    cols = [str(c) for c in table.columns]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for row in table.itertuples(index=False):
        lines.append("| " + " | ".join(_cell(v, c) for c, v in zip(table.columns, row, strict=True)) + " |")
    return "\n".join(lines)


def _cell(value: object, column: object = "") -> str:
    """A table cell as text: p-value columns by :func:`format_p`, other floats to 4 significant digits, NaN as -."""
    if is_p_column(column) and isinstance(value, int | float):
        return format_p(float(value))
    if isinstance(value, float):
        return "-" if value != value else f"{value:.4g}"  # NaN: no value
    return str(value).replace("|", "\\|")


def to_html(title: str, sections: list[Section], images: dict[str, bytes]) -> str:
    """The report as one self-contained HTML page."""
    body = [f"<h1>{html.escape(title)}</h1>"]
    for section in ordered(sections):
        if section.appendix and section is first_appendix(sections):
            body.append(f"<h1>{APPENDICES}</h1>")
        body.append(f"<h2>{html.escape(section.title)}</h2>")
        body.append(_paragraphs(section.text))
        for caption, table in section.tables:
            body.append(f"<h4>{html.escape(caption)}</h4>")
            body.append(_html_table(table))
        for fig in section.figures:
            data = base64.b64encode(images[fig.name]).decode("ascii")
            body.append(f'<figure id="{fig.name}"><img alt="{html.escape(fig.caption)}" '
                        f'src="data:image/png;base64,{data}"><figcaption>{html.escape(fig.caption)}'
                        "</figcaption></figure>")
    return (f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>{html.escape(title)}"
            f"</title><style>{CSS}</style></head><body>{''.join(body)}</body></html>\n")


def _paragraphs(text: str) -> str:
    """Blocks separated by a blank line: a block of "- " lines is a list, any other a paragraph."""
    out = []
    for block in (b for b in text.split("\n\n") if b.strip()):
        lines = [x for x in block.splitlines() if x.strip()]
        if all(line.startswith("- ") for line in lines):
            out.append("<ul>" + "".join(f"<li>{_inline(line[2:])}</li>" for line in lines) + "</ul>")
        else:
            out.append(f"<p>{_inline(block)}</p>")
    return "".join(out)


def _inline(text: str) -> str:
    import re

    out = html.escape(text)
    out = re.sub(r"\*\*(.+?)\*\*", r"<b>\1</b>", out)
    out = re.sub(r"`(.+?)`", r"<code>\1</code>", out)
    return re.sub(r"\*(.+?)\*", r"<i>\1</i>", out)


def _html_table(table: pd.DataFrame) -> str:
    head = "".join(f"<th>{html.escape(str(c))}</th>" for c in table.columns)
    rows = []
    for row in table.itertuples(index=False):
        cells = []
        for col, value in zip(table.columns, row, strict=True):
            css = f' class="{str(value).replace(" ", "-")}"' if col == "verdict" else ""
            cells.append(f"<td{css}>{html.escape(_cell(value, col))}</td>")
        rows.append("<tr>" + "".join(cells) + "</tr>")
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(rows)}</tbody></table>"


def render_all(title: str, sections: list[Section], folder: Path,
               drawn: dict[str, bytes] | None = None) -> tuple[Path, Path]:
    """Write ``report.html`` and ``report.md`` (with PNGs) into ``folder``; ``drawn``: figures' PNGs already made."""
    folder.mkdir(parents=True, exist_ok=True)
    drawn = drawn or {}
    images = {fig.name: drawn[fig.name] if fig.name in drawn else png(fig) for s in sections for fig in s.figures}
    for s in sections:
        for name, table in s.files.items():
            table.to_csv(folder / f"{name}.csv", index=False)
    md = folder / "report.md"
    md.write_text(markdown(title, sections, folder, images))
    page = folder / "report.html"
    page.write_text(to_html(title, sections, images))
    return page, md
