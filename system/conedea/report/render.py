"""The report of ``conedea paper`` as Markdown and as self-contained HTML (images embedded, no
Markdown library): rendering only, from the figures :mod:`conedea.report.paper` computed."""

from __future__ import annotations

import base64
from pathlib import Path


def markdown(figures: list, ctx, total: float) -> str:
    """The report in Markdown: per figure its images, data files, the paper's statements beside ours,
    notes and settings."""
    lines = ["# conedea: the paper's results for this speaker", "",
             f"Speaker: n = {ctx.params.n} elements; parameters in `parameters.json`. "
             f"{'Quick run (coarser sweeps). ' if ctx.quick else ''}Total time {total:.1f} s.", ""]
    checked = [s for f in figures for s in f.statements if s.holds is not None]
    held = sum(1 for s in checked if s.holds)
    lines += [f"**{held} of {len(checked)} statements of the paper hold** for this speaker.", ""]
    for f in figures:
        lines += [f"## {f.title}", ""]
        if f.error:
            lines += [f"**This figure failed:** `{f.error}`", ""]
            continue
        for name in f.files:
            if name.endswith(".png"):
                lines += [f"![{name}]({name})", ""]
        data = [n for n in f.files if not n.endswith(".png")]
        if data:
            lines += ["Files: " + ", ".join(f"[{n}]({n})" for n in data), ""]
        if f.statements:
            lines += ["| the paper says | we get | holds |", "|---|---|---|"]
            for s in f.statements:
                mark = "n/a" if s.holds is None else ("yes" if s.holds else "**no**")
                lines.append(f"| {s.claim} | {s.ours} | {mark} |")
        for note in f.notes:
            lines += ["", note]
        shown = {k: f"{v:.4g}" if isinstance(v, float) else v for k, v in f.settings.items()}
        lines += ["", "Settings: " + ", ".join(f"{k}: {v}" for k, v in shown.items()) + f"; {f.seconds:.1f} s", ""]
    return "\n".join(lines) + "\n"


def html(markdown: str, out: Path) -> str:
    """A self-contained HTML version of the report (images embedded), without a Markdown library."""
    import html as _h

    body = []
    table = False
    for line in markdown.splitlines():
        if line.startswith("|"):
            cells = [c.strip() for c in line.strip("|").split("|")]
            if set("".join(cells)) <= set("-"):
                continue
            tag = "th" if not table else "td"
            if not table:
                body.append("<table>")
                table = True
            body.append("<tr>" + "".join(f"<{tag}>{_inline(_h.escape(c))}</{tag}>" for c in cells) + "</tr>")
            continue
        if table:
            body.append("</table>")
            table = False
        if line.startswith("!["):
            name = line[line.index("(") + 1 : -1]
            data = base64.b64encode((out / name).read_bytes()).decode()
            body.append(f'<p><img alt="{name}" src="data:image/png;base64,{data}" style="max-width:100%"></p>')
        elif line.startswith("## "):
            body.append(f"<h2>{_h.escape(line[3:])}</h2>")
        elif line.startswith("# "):
            body.append(f"<h1>{_h.escape(line[2:])}</h1>")
        elif line.strip():
            body.append(f"<p>{_inline(_h.escape(line))}</p>")
    if table:
        body.append("</table>")
    style = ("body{font-family:sans-serif;max-width:60em;margin:auto;padding:1em}"
             "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:.3em .6em;vertical-align:top}")
    return f"<!DOCTYPE html>\n<html><head><meta charset='utf-8'><title>conedea report</title><style>{style}</style></head><body>\n" \
           + "\n".join(body) + "\n</body></html>\n"


def _inline(text: str) -> str:
    import re

    text = re.sub(r"\*\*(.+?)\*\*", r"<b>\1</b>", text)
    text = re.sub(r"`(.+?)`", r"<code>\1</code>", text)
    return re.sub(r"\[([^\]]+)\]\(([^)]+)\)", r'<a href="\2">\1</a>', text)
