"""Self-contained HTML pages: one file with its images, video, data and script inline, no
network.

The run, sweep and analysis reports (cosim.master.run_report, cosim.sweep.page, cosim.analysis.page)
build their pages with `Page`: a title, a verdict banner, headings, tables, figures, code.
Files are embedded as ``data:`` URIs, so a page can be mailed alone and opens offline.
"""
from __future__ import annotations

import base64
import html
import json
import math
import re
from pathlib import Path
from typing import Iterable, Sequence

MEDIA_TYPES = {".png": "image/png", ".gif": "image/gif", ".svg": "image/svg+xml",
               ".jpg": "image/jpeg", ".mp4": "video/mp4", ".webm": "video/webm"}

STYLE = """
body { font: 15px/1.45 system-ui, sans-serif; margin: 0 auto; max-width: 1180px;
       padding: 0 1.2em 3em; color: #1c1c1c; }
h1 { margin: 0.8em 0 0.1em; } h2 { margin-top: 1.6em; border-bottom: 1px solid #ccc; }
.subtitle { color: #555; margin: 0 0 1em; }
.banner { padding: 0.7em 1em; border-radius: 6px; font-weight: 600; margin: 0.8em 0; }
.banner.passed { background: #dcf3dc; border: 1px solid #3c9a3c; }
.banner.failed { background: #fadcdc; border: 1px solid #c03030; }
.banner.interrupted { background: #fdf0cc; border: 1px solid #c9a000; }
.banner.notice { background: #e6eefa; border: 1px solid #4a74b8; }
table { border-collapse: collapse; margin: 0.6em 0; font-variant-numeric: tabular-nums; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: left; vertical-align: top; }
th { background: #f0f0f0; } td.number { text-align: right; }
td.pass { background: #dcf3dc; } td.fail { background: #fadcdc; }
figure { margin: 1em 0; } figcaption { color: #555; font-size: 0.9em; }
figure img, figure video { max-width: 100%; border: 1px solid #ddd; }
pre { background: #f6f6f6; padding: 0.8em; overflow-x: auto; font-size: 0.85em; }
code { font-size: 0.92em; }
.picker { columns: 4; font-size: 0.8em; max-height: 13em; overflow-y: auto;
          border: 1px solid #ddd; padding: 0.4em; }
.picker label { display: block; white-space: nowrap; }
.readout { font-size: 0.85em; min-height: 1.4em; margin: 0.3em 0; font-variant-numeric: tabular-nums; }
canvas.signal-panel { width: 100%; border: 1px solid #ddd; margin-bottom: 0.4em; cursor: crosshair; }
"""


def data_uri(path: Path) -> str:
    """The file at `path` as a ``data:`` URI (its media type from the suffix)."""
    path = Path(path)
    media = MEDIA_TYPES.get(path.suffix.lower())
    if media is None:
        raise ValueError(f"{path}: no media type for {path.suffix!r} (known: {', '.join(MEDIA_TYPES)})")
    return f"data:{media};base64,{base64.b64encode(path.read_bytes()).decode('ascii')}"


def format_value(value) -> str:
    """A cell's text: numbers to 4 significant digits, booleans and None as words."""
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return format(value, ".4g") if math.isfinite(value) else str(value)
    if isinstance(value, (list, tuple)):
        return ", ".join(format_value(v) for v in value)
    return str(value)


class Page:
    """An HTML page under construction; `write` puts it in one file."""

    def __init__(self, title: str, subtitle: str | None = None):
        self.title = title
        self.parts = [f"<h1>{html.escape(title)}</h1>"]
        if subtitle:
            self.parts.append(f'<p class="subtitle">{html.escape(subtitle)}</p>')

    def banner(self, kind: str, text: str) -> None:
        """A coloured line at this point: kind ``passed``, ``failed``, ``interrupted``, ``notice``."""
        self.parts.append(f'<div class="banner {kind}" id="verdict">{html.escape(text)}</div>')

    def heading(self, text: str, level: int = 2) -> None:
        self.parts.append(f"<h{level}>{html.escape(text)}</h{level}>")

    def paragraph(self, text: str) -> None:
        self.parts.append(f"<p>{_inline(text)}</p>")

    def table(self, header: Sequence[str], rows: Iterable[Sequence], table_id: str | None = None,
              verdict_column: int | None = None) -> None:
        """A table of escaped, formatted cells; the `verdict_column`'s booleans read "pass" or
        "FAIL" on green or red, numbers are right-aligned."""
        ident = f' id="{table_id}"' if table_id else ""
        lines = [f"<table{ident}><thead><tr>"
                 + "".join(f"<th>{html.escape(h)}</th>" for h in header) + "</tr></thead><tbody>"]
        for row in rows:
            cells = []
            for column, value in enumerate(row):
                classes = []
                if isinstance(value, (int, float)) and not isinstance(value, bool):
                    classes.append("number")
                if column == verdict_column and isinstance(value, bool):
                    classes.append("pass" if value else "fail")
                css = f' class="{" ".join(classes)}"' if classes else ""
                text = (("pass" if value else "FAIL") if column == verdict_column
                        and isinstance(value, bool) else format_value(value))
                cells.append(f"<td{css}>{html.escape(text)}</td>")
            lines.append("<tr>" + "".join(cells) + "</tr>")
        lines.append("</tbody></table>")
        self.parts.append("\n".join(lines))

    def image(self, path: Path, caption: str) -> None:
        """A figure with the image file at `path` inline."""
        self.parts.append(f'<figure><img src="{data_uri(path)}" alt="{html.escape(caption)}">'
                          f"<figcaption>{html.escape(caption)}</figcaption></figure>")

    def video(self, path: Path, caption: str) -> None:
        """A figure with the video (or animated GIF) at `path` inline, with controls."""
        if Path(path).suffix.lower() == ".gif":
            self.image(path, caption)
            return
        self.parts.append(f'<figure><video controls muted preload="auto" src="{data_uri(path)}">'
                          f"</video><figcaption>{html.escape(caption)}</figcaption></figure>")

    def code(self, text: str, caption: str | None = None) -> None:
        if caption:
            self.parts.append(f"<p><code>{html.escape(caption)}</code></p>")
        self.parts.append(f"<pre>{html.escape(text)}</pre>")

    def details(self, summary: str, text: str) -> None:
        """A folded block of preformatted text (raw JSON, logs)."""
        self.parts.append(f"<details><summary>{html.escape(summary)}</summary>"
                          f"<pre>{html.escape(text)}</pre></details>")

    def markdown(self, text: str, base_dir: Path) -> None:
        """The Markdown the reports write (headings, bullets, pipe tables, images, paragraphs),
        images read from `base_dir` and inlined."""
        lines = text.splitlines()
        i = 0
        while i < len(lines):
            line = lines[i]
            if not line.strip():
                i += 1
            elif line.startswith("#"):
                hashes = len(line) - len(line.lstrip("#"))
                self.heading(line[hashes:].strip(), min(hashes + 1, 4))
                i += 1
            elif (image := re.fullmatch(r"!\[(.*)\]\((.+)\)\s*", line)):
                self.image(base_dir / image.group(2), image.group(1))
                i += 1
            elif line.startswith("|"):
                block = []
                while i < len(lines) and lines[i].startswith("|"):
                    block.append([cell.strip() for cell in lines[i].strip().strip("|").split("|")])
                    i += 1
                rows = [row for row in block[1:] if not all(set(c) <= set("-: ") for c in row)]
                self.table(block[0], rows)
            elif line.startswith("- "):
                items = []
                while i < len(lines) and lines[i].startswith("- "):
                    items.append(f"<li>{_inline(lines[i][2:])}</li>")
                    i += 1
                self.parts.append("<ul>" + "".join(items) + "</ul>")
            else:
                block = []
                while i < len(lines) and lines[i].strip() and not lines[i].startswith(("#", "|", "- ", "![")):
                    block.append(lines[i])
                    i += 1
                self.parts.append(f"<p>{_inline(' '.join(block))}</p>")

    def raw(self, markup: str) -> None:
        """Markup as it is (the caller escapes)."""
        self.parts.append(markup)

    def data(self, element_id: str, value) -> None:
        """`value` as JSON in a ``<script type="application/json">`` for the page's script."""
        text = json.dumps(value, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")
        self.parts.append(f'<script type="application/json" id="{element_id}">{text}</script>')

    def script(self, code: str) -> None:
        self.parts.append(f"<script>{code}</script>")

    def html(self) -> str:
        return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
                f"<title>{html.escape(self.title)}</title>"
                # nothing to fetch: no favicon request, no external resource
                "<link rel=\"icon\" href=\"data:,\">"
                f"<style>{STYLE}</style></head><body>\n" + "\n".join(self.parts)
                + "\n</body></html>\n")

    def write(self, path: Path) -> Path:
        path = Path(path)
        path.write_text(self.html())
        return path


def _inline(text: str) -> str:
    """Escaped text with Markdown's `code` spans."""
    return re.sub(r"`([^`]+)`", r"<code>\1</code>", html.escape(text))
