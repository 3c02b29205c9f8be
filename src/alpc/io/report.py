"""Reports as data: a list of blocks rendered to Markdown (figures as PNG files beside it) and
to one self-contained HTML page (figures embedded), so the two never disagree.

Blocks: ("h1" | "h2" | "h3" | "p" | "warn", text), ("table", headers, rows),
("img", relative file name, caption, png bytes).
"""
from __future__ import annotations

import math

import numpy as np


def count_text(n, noun: str, digits: int = 3) -> str:
    """``1 cycle``, ``3 cycles``, ``2.16 cycles``: a count and its noun, singular only for one.

    >>> count_text(1, "cycle"), count_text(3, "cycle"), count_text(2.1634, "cycle")
    ('1 cycle', '3 cycles', '2.16 cycles')
    """
    return f"{n:.{digits}g} {noun}{'' if n == 1 else 's'}"


def fmt(value, digits=4):
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    if isinstance(value, (int, np.integer)):
        return str(value)
    if isinstance(value, (float, np.floating)):
        return f"{value:.{digits}g}"
    return str(value)


def render_markdown(blocks) -> str:
    """Report blocks -> Markdown."""
    out = []
    for block in blocks:
        kind = block[0]
        if kind in ("h1", "h2", "h3"):
            out.append("#" * int(kind[1]) + " " + block[1])
        elif kind == "p":
            out.append(block[1])
        elif kind == "warn":
            out.append(f"> **Warning:** {block[1]}")
        elif kind == "table":
            headers, rows = block[1], block[2]
            out.append("| " + " | ".join(headers) + " |\n|" + "---|" * len(headers))
            out[-1] += "".join("\n| " + " | ".join(fmt(c) for c in row) + " |" for row in rows)
        elif kind == "img":
            out.append(f"![{block[2]}]({block[1]})")
    return "\n\n".join(out) + "\n"


def render_html(blocks, title: str) -> str:
    """Report blocks -> one self-contained HTML page (figures embedded as base64 PNG)."""
    import base64
    from html import escape

    body = []
    for block in blocks:
        kind = block[0]
        if kind in ("h1", "h2", "h3"):
            body.append(f"<{kind}>{escape(block[1])}</{kind}>")
        elif kind == "p":
            body.append(f"<p>{escape(block[1])}</p>")
        elif kind == "warn":
            body.append(f'<p class="warn"><b>Warning:</b> {escape(block[1])}</p>')
        elif kind == "table":
            head = "".join(f"<th>{escape(h)}</th>" for h in block[1])
            rows = "".join("<tr>" + "".join(f"<td>{escape(fmt(c))}</td>" for c in row) + "</tr>" for row in block[2])
            body.append(f"<table><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>")
        elif kind == "img":
            data = base64.b64encode(block[3]).decode("ascii")
            body.append(f'<figure><img alt="{escape(block[2])}" src="data:image/png;base64,{data}">'
                        f"<figcaption>{escape(block[2])}</figcaption></figure>")
    style = ("body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}"
             "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;padding:3px 8px;"
             "text-align:right}th{background:#eee}img{max-width:100%}.warn{background:#fff3cd;padding:6px}")
    return (f"<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>{escape(title)}</title>"
            f"<style>{style}</style></head><body>\n" + "\n".join(body) + "\n</body></html>\n")


def figure_png(fig) -> bytes:
    import io

    from alpc.io.figures import pyplot as _pyplot

    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=100)
    _pyplot().close(fig)
    return buffer.getvalue()


def write_report(blocks, folder, stem: str, title: str) -> list:
    """Write ``stem``.md (figures as PNG files beside it) and a self-contained ``stem``.html."""
    from pathlib import Path

    folder = Path(folder)
    written = []
    for block in blocks:
        if block[0] == "img":
            (folder / block[1]).parent.mkdir(parents=True, exist_ok=True)
            (folder / block[1]).write_bytes(block[3])
            written.append(folder / block[1])
    (folder / f"{stem}.md").write_text(render_markdown(blocks), encoding="utf-8")
    (folder / f"{stem}.html").write_text(render_html(blocks, title), encoding="utf-8")
    return written + [folder / f"{stem}.md", folder / f"{stem}.html"]


