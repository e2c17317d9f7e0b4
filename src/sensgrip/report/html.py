"""A small self-contained HTML renderer: sections of text, embedded figures and result tables.

No template engine and no network: the page is one string with its CSS inline and every figure
embedded as a base64 PNG (drawn with matplotlib's Agg renderer, :func:`figure_png`).  The layout
is responsive: one column that is at most 62 rem wide, figures scale to the width of the screen,
and a wide table scrolls inside its own box, so a 390 px phone shows the page without sideways
scrolling of the page itself.

Numbers in tables are written by :func:`format_number` inside ``<span class="v">`` so that a
reader (or a test) can take them back out of the page.
"""

from __future__ import annotations

import base64
import html
import io
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

__all__ = [
    "EmbeddedFigure",
    "Section",
    "Table",
    "figure_png",
    "format_number",
    "render_page",
]

#: significant digits of every displayed number
SIGNIFICANT_DIGITS = 4

CSS = """
:root { --fg: #1d2329; --muted: #5b6670; --line: #d9dee3; --accent: #1f6feb; --good: #1a7f37; --bg: #ffffff; }
* { box-sizing: border-box; }
html { -webkit-text-size-adjust: 100%; }
body { margin: 0; padding: 0 1rem 3rem; color: var(--fg); background: var(--bg);
       font: 16px/1.5 system-ui, -apple-system, "Segoe UI", Roboto, Helvetica, Arial, sans-serif; }
main { max-width: 62rem; margin: 0 auto; }
h1 { font-size: 1.7rem; line-height: 1.25; margin: 1.5rem 0 0.5rem; }
h2 { font-size: 1.3rem; margin: 2.2rem 0 0.4rem; padding-top: 0.6rem; border-top: 1px solid var(--line); }
h2 small { color: var(--muted); font-weight: normal; font-size: 0.85rem; display: block; }
p, li { max-width: 48rem; }
nav ol { padding-left: 1.3rem; columns: 2 16rem; }
figure { margin: 1rem 0; }
figure img { display: block; width: 100%; max-width: 46rem; height: auto; border: 1px solid var(--line); }
figcaption { color: var(--muted); font-size: 0.9rem; max-width: 46rem; }
.scroll { overflow-x: auto; -webkit-overflow-scrolling: touch; max-width: 100%; }
table { border-collapse: collapse; font-size: 0.9rem; min-width: 36rem; width: 100%; }
th, td { text-align: left; vertical-align: top; padding: 0.35rem 0.5rem; border-bottom: 1px solid var(--line); }
th { background: #f3f5f7; position: sticky; top: 0; }
td.num { white-space: nowrap; font-variant-numeric: tabular-nums; }
td small, .note { color: var(--muted); font-size: 0.8rem; white-space: normal; display: block; }
td.better { color: var(--good); font-weight: 600; }
.meta { color: var(--muted); font-size: 0.85rem; }
code { font-size: 0.9em; }
@media (max-width: 40rem) { body { font-size: 15px; padding: 0 0.6rem 2rem; } h1 { font-size: 1.35rem; } }
"""


def format_number(value: float | None, digits: int = SIGNIFICANT_DIGITS) -> str:
    """``value`` with ``digits`` significant digits (no exponent between 1e-4 and 1e6); "-" for None."""
    if value is None:
        return "-"
    if not math.isfinite(value):
        raise ValueError(f"format_number: value must be finite, got {value!r}")
    if value == 0.0:
        return "0"
    text = f"{value:.{digits}g}"
    return text


def figure_png(fig: Any, dpi: int = 100) -> bytes:
    """PNG bytes of a matplotlib figure, drawn by the Agg renderer (no display needed)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)  # attaches the Agg canvas: no pyplot, no global backend state
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


@dataclass(frozen=True, slots=True)
class EmbeddedFigure:
    """An embedded figure: PNG bytes, a caption and an alternative text."""

    key: str
    png: bytes
    caption: str
    alt: str

    def __post_init__(self) -> None:
        if not self.png.startswith(b"\x89PNG"):
            raise ValueError(f"EmbeddedFigure {self.key}: png must be PNG bytes")

    def html(self) -> str:
        data = base64.b64encode(self.png).decode("ascii")
        return (f'<figure id="fig-{html.escape(self.key)}"><img src="data:image/png;base64,{data}" '
                f'alt="{html.escape(self.alt)}" loading="eager">'
                f"<figcaption>{html.escape(self.caption)}</figcaption></figure>")


@dataclass(frozen=True, slots=True)
class Table:
    """A table: header cells and rows of HTML cell strings (made with :func:`cell`)."""

    key: str
    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]

    def html(self) -> str:
        head = "".join(f"<th>{html.escape(h)}</th>" for h in self.header)
        body = "".join(f"<tr>{''.join(r)}</tr>" for r in self.rows)
        return (f'<div class="scroll"><table id="table-{html.escape(self.key)}"><thead><tr>{head}</tr></thead>'
                f"<tbody>{body}</tbody></table></div>")


def cell(text: str = "", *, value: float | None = None, sigma: float | None = None, small: str = "",
         cls: str = "", key: str = "", column: str = "") -> str:
    """One ``<td>``: an optional number (``span.v``) with its +- (``span.s``), text, a small note."""
    parts = []
    if value is not None:
        parts.append(f'<span class="v">{format_number(value)}</span>')
        if sigma is not None:
            parts.append(f'<span class="s"> &plusmn; {format_number(sigma, 2)}</span>')
    if text:
        parts.append(html.escape(text))
    if small:
        parts.append(f"<small>{html.escape(small)}</small>")
    attrs = f' class="{cls}"' if cls else ""
    if key:
        attrs += f' data-key="{html.escape(key)}" data-column="{html.escape(column)}"'
    return f"<td{attrs}>{''.join(parts) or '-'}</td>"


@dataclass(frozen=True, slots=True)
class Section:
    """A section: a title, a subtitle (the thesis's section), paragraphs, figures and tables."""

    key: str
    title: str
    subtitle: str = ""
    paragraphs: tuple[str, ...] = ()
    figures: tuple[EmbeddedFigure, ...] = ()
    tables: tuple[Table, ...] = field(default=())

    def html(self) -> str:
        sub = f"<small>{html.escape(self.subtitle)}</small>" if self.subtitle else ""
        text = "".join(f"<p>{html.escape(p)}</p>" for p in self.paragraphs)
        figs = "".join(f.html() for f in self.figures)
        tables = "".join(t.html() for t in self.tables)
        return f'<section id="{html.escape(self.key)}"><h2>{html.escape(self.title)}{sub}</h2>{text}{figs}{tables}</section>'


def render_page(title: str, intro: Sequence[str], sections: Sequence[Section], footer: str = "") -> str:
    """The whole page: title, introduction, a table of contents, the sections, a footer line."""
    toc = "".join(f'<li><a href="#{html.escape(s.key)}">{html.escape(s.title)}</a></li>' for s in sections)
    body = "".join(s.html() for s in sections)
    intro_html = "".join(f"<p>{html.escape(p)}</p>" for p in intro)
    foot = f'<p class="meta">{html.escape(footer)}</p>' if footer else ""
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
            f"<title>{html.escape(title)}</title><style>{CSS}</style></head><body><main>"
            f"<h1>{html.escape(title)}</h1>{intro_html}<nav><ol>{toc}</ol></nav>{body}{foot}</main></body></html>\n")
