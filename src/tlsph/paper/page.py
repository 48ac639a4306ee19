"""The page of a judged report: blocks (headings, paragraphs, lists, tables, figures) rendered to Markdown and to a
standalone HTML page. It knows no report: the caller gives the title, the sections, the figures and the marks of
its verdicts (the bold words a page colours, :class:`Mark`).

Markdown (``report.md``) is the source; the HTML page (``report.html``) is that Markdown rendered by markdown-it-py
(CommonMark with its table rule, raw HTML off, so every text is escaped), with heading anchors, a table of contents,
verdicts coloured by CSS class, and figures as <figure> with alt text and a caption, embedded as PNG re-encoded
with a small palette (Pillow) so that the page stands alone at a few MB.
"""

from __future__ import annotations

import base64
import html as _html
import io
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from markdown_it import MarkdownIt
from PIL import Image

from tlsph.text import md_table, number

EMBED_COLOURS = 32  # palette of an embedded figure: a line plot needs few colours
CSS = (
    "body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;line-height:1.45;"
    "color:#222}h1,h2,h3{line-height:1.25}h2{border-bottom:1px solid #ddd;padding-bottom:.2em;margin-top:2em}"
    "h3{margin-top:1.6em}:target{scroll-margin-top:1em;background:#fffbe6}"
    ".table-wrap{overflow-x:auto;margin:.6em 0}table{border-collapse:collapse;font-size:88%}"
    "td,th{border:1px solid #bbb;padding:2px 6px;vertical-align:top}th{background:#eee;text-align:left}"
    "img{max-width:100%;height:auto}figure{margin:1.2em 0}figcaption{font-size:90%;color:#333;margin-top:.3em}"
    "code{background:#f4f4f4;padding:0 .2em}nav.toc{background:#f8f8f8;border:1px solid #ddd;padding:.4em 1em}"
    "nav.toc h2{margin-top:.4em;border:none}nav.toc ul{margin:.2em 0;padding-left:1.4em}nav.toc>ul>li{margin:.15em 0}"
    "b.verdict{padding:0 .3em;border-radius:3px}"
)
"""The page's style; :func:`css` adds the colours of the caller's marks."""


@dataclass(frozen=True)
class Mark:
    """How the page shows a verdict, a bold word (``**holds**``): its CSS class, background and text colour, on
    the bold word and on a table cell that starts with it."""

    css_class: str
    background: str
    colour: str


def fmt(x, spec=".3g") -> str:
    """A number of a table cell (:func:`tlsph.text.number`): "-" for None and non-finite values, integers as they
    are."""
    return number(x, spec, nan="-")


def css(marks: dict[str, Mark]) -> str:
    """:data:`CSS` with the colours of ``marks`` (links in a marked cell take its colour)."""
    cls = [m.css_class for m in marks.values()]
    return (CSS + "".join(f"td.{m.css_class},b.{m.css_class}{{background:{m.background};color:{m.colour}}}"
                          for m in marks.values())
            + (",".join(f"td.{c} a" for c in cls) + "{color:inherit}" if cls else ""))


def slug(text: str, seen: dict[str, int]) -> str:
    """The anchor of a heading, as GitHub makes it (lower case, punctuation dropped, spaces to hyphens, "-1",
    "-2" ... on repeats), from its text without Markdown marks; ``seen`` counts the anchors so far."""
    s = re.sub(r"[^\w\- ]", "", re.sub(r"[*`]", "", text).strip().lower()).replace(" ", "-")
    n = seen.get(s, 0)
    seen[s] = n + 1
    return s if n == 0 else f"{s}-{n}"


def _markdown_it(marks: dict[str, Mark]) -> MarkdownIt:
    """CommonMark with tables, raw HTML off; **bold** as <b> (with the mark's class when it is one of ``marks``)
    and a table cell that holds a marked word classed by it."""
    md = MarkdownIt("commonmark", {"html": False}).enable("table")
    cell = re.compile(r"^\[?\*\*(" + "|".join(map(re.escape, marks)) + r")\*\*") if marks else None

    def strong_open(self, tokens, idx, options, env):
        nxt = tokens[idx + 1] if idx + 1 < len(tokens) else None
        m = marks.get(nxt.content) if nxt is not None and nxt.type == "text" else None
        return f'<b class="verdict {m.css_class}">' if m else "<b>"

    def strong_close(self, tokens, idx, options, env):
        return "</b>"

    def td_open(self, tokens, idx, options, env):
        nxt = tokens[idx + 1] if idx + 1 < len(tokens) else None
        m = cell.match(nxt.content.strip()) if cell and nxt is not None and nxt.type == "inline" else None
        if m:
            tokens[idx].attrSet("class", marks[m.group(1)].css_class)
        return self.renderToken(tokens, idx, options, env)

    md.add_render_rule("strong_open", strong_open)
    md.add_render_rule("strong_close", strong_close)
    md.add_render_rule("td_open", td_open)
    return md


def embed_png(path: Path) -> tuple[str, int | None, int | None]:
    """(base64 of the PNG to embed, width, height in pixels): the figure re-encoded with a palette of
    :data:`EMBED_COLOURS` colours (no dithering), or as it is when that is not smaller or Pillow cannot read it."""
    raw = Path(path).read_bytes()
    data, w, h = raw, None, None
    try:
        with Image.open(io.BytesIO(raw)) as im:
            im.load()
            w, h = im.size
            pal = im.convert("RGB").quantize(EMBED_COLOURS, method=Image.Quantize.FASTOCTREE,
                                             dither=Image.Dither.NONE)
        buf = io.BytesIO()
        pal.save(buf, "PNG", optimize=True)
        if len(buf.getvalue()) < len(raw):
            data = buf.getvalue()
    except (OSError, ValueError):  # not an image Pillow reads: embedded as it is
        pass
    return base64.b64encode(data).decode("ascii"), w, h


def _alt(caption: str) -> str:
    """A figure's alt text: its caption's first sentence, without Markdown marks."""
    first = re.split(r"(?<=[\w)])\.\s+(?=[A-Z])", caption.strip(), maxsplit=1)[0]
    return re.sub(r"[*`]", "", first).rstrip(".")


class Doc:
    """Blocks rendered to Markdown and to a standalone HTML page (figures embedded as base64 PNG).

    Headings get GitHub-style anchors; a heading given a ``key`` can be linked from any text as
    ``[text](#@key)`` (:meth:`ref`), resolved to its anchor when rendered. :meth:`toc` places the table of
    contents (headings of levels 2 and 3). ``marks``: the bold words the page colours (verdict -> :class:`Mark`)."""

    def __init__(self, root: Path, marks: dict[str, Mark] | None = None):
        self.blocks: list[tuple[str, Any]] = []
        self.root = root
        self.marks = dict(marks or {})

    def h(self, level: int, text: str, key: str | None = None):
        self.blocks.append(("h", (level, text, key)))

    def p(self, text: str):
        self.blocks.append(("p", text))

    def ul(self, items: list[str]):
        self.blocks.append(("ul", items))

    def table(self, rows: list[list[str]]):
        self.blocks.append(("table", rows))

    def toc(self):
        self.blocks.append(("toc", None))

    def fig(self, path: Path, caption: str, alt: str | None = None):
        if Path(path).is_file():
            self.blocks.append(("fig", (Path(path), caption, alt or _alt(caption))))

    @staticmethod
    def ref(key: str) -> str:
        """The link target of the heading with ``key``: ``f"[text]({Doc.ref(key)})"``."""
        return f"#@{key}"

    # the parts shared by both renderings

    def _anchors(self) -> tuple[dict[int, str], dict[str, str]]:
        """block index -> anchor of each heading; key -> anchor."""
        seen: dict[str, int] = {"contents": 1}
        ids, keys = {}, {}
        for i, (kind, b) in enumerate(self.blocks):
            if kind == "h":
                ids[i] = slug(b[1], seen)
                if b[2]:
                    keys[b[2]] = ids[i]
        return ids, keys

    def _md(self, kind: str, b, ids: dict[int, str], i: int) -> str:
        """The Markdown of one block but a figure's (the same in report.md and in the page)."""
        if kind == "h":
            return "#" * b[0] + " " + b[1]
        if kind == "p":
            return b
        if kind == "ul":
            return "\n".join(f"- {x}" for x in b)
        if kind == "table":
            return "\n".join(md_table(b[0], b[1:], escape=True))
        if kind == "toc":
            out = []
            for j, (k, hb) in enumerate(self.blocks):
                if k == "h" and hb[0] in (2, 3):
                    text = re.sub(r"[\[\]]", "", hb[1])
                    out.append("  " * (hb[0] - 2) + f"- [{text}](#{ids[j]})")
            return "\n".join(out)
        raise ValueError(kind)

    def markdown(self, md_dir: Path) -> str:
        ids, keys = self._anchors()
        out, n = [], 0
        for i, (kind, b) in enumerate(self.blocks):
            if kind == "fig":
                n += 1
                rel = Path(relpath(b[0], md_dir)).as_posix()
                alt = re.sub(r"([\[\]])", r"\\\1", b[2])
                out.append(f"![{alt}]({rel})\n\n*Figure {n}. {b[1].replace('*', chr(92) + '*')}*")
            elif kind == "toc":
                out.append("**Contents**\n\n" + self._md(kind, b, ids, i))
            else:
                out.append(_resolve(self._md(kind, b, ids, i), keys))
            out.append("")
        return "\n".join(out)

    def html(self, title: str) -> str:
        md = _markdown_it(self.marks)
        ids, keys = self._anchors()
        e = _html.escape
        out = ["<!DOCTYPE html>", "<html lang='en'><head><meta charset='utf-8'>",
               "<meta name='viewport' content='width=device-width, initial-scale=1'>",
               f"<title>{e(title)}</title><style>{css(self.marks)}</style></head><body>"]
        n = 0
        for i, (kind, b) in enumerate(self.blocks):
            if kind == "h":
                out.append(f"<h{b[0]} id=\"{e(ids[i])}\">{md.renderInline(_resolve(b[1], keys))}</h{b[0]}>")
            elif kind == "fig":
                n += 1
                data, w, hgt = embed_png(b[0])
                size = f" width=\"{w}\" height=\"{hgt}\"" if w and hgt else ""
                out.append(f"<figure id=\"figure-{n}\"><img src=\"data:image/png;base64,{data}\" alt=\"{e(b[2])}\""
                           f"{size}><figcaption><b>Figure {n}.</b> {md.renderInline(b[1])}</figcaption></figure>")
            elif kind == "toc":
                out.append("<nav class=\"toc\" aria-label=\"Contents\"><h2 id=\"contents\">Contents</h2>"
                           + md.render(self._md(kind, b, ids, i)) + "</nav>")
            elif kind == "table":
                out.append("<div class=\"table-wrap\">" + md.render(_resolve(self._md(kind, b, ids, i), keys))
                           + "</div>")
            else:
                out.append(md.render(_resolve(self._md(kind, b, ids, i), keys)))
        out.append("</body></html>")
        return "\n".join(out)


def _resolve(text: str, keys: dict[str, str]) -> str:
    """Links to a heading's key (``](#@key)``) as links to its anchor."""
    return re.sub(r"\]\(#@([\w.-]+)\)", lambda m: f"](#{keys.get(m.group(1), m.group(1))})", text)


def relpath(p: Path, start: Path) -> str:
    return os.path.relpath(p, start)
