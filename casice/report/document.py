"""The report as a document: sections of typed blocks, rendered to Markdown and to HTML.

The HTML is self-contained: figures are embedded as base64 PNG from the bytes the stages
made (nothing is read back from disk), tables are converted from their Markdown.
"""

from __future__ import annotations

import base64
import html
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

from .prose import Sentence

__all__ = [
    "Block",
    "Code",
    "Figure",
    "Heading",
    "KeyFinding",
    "Paragraph",
    "Section",
    "Table",
    "render_html",
    "render_markdown",
]


@dataclass(frozen=True)
class Paragraph:
    """Running text: literal strings and generated :class:`~casice.report.prose.Sentence` s."""

    parts: tuple[str | Sentence, ...]

    @property
    def text(self) -> str:
        """The paragraph as one line of text."""
        return " ".join(str(p).strip() for p in self.parts if str(p).strip())

    @property
    def sentences(self) -> tuple[Sentence, ...]:
        """The generated sentences among the parts (each checkable against its data)."""
        return tuple(p for p in self.parts if isinstance(p, Sentence))


@dataclass(frozen=True)
class Heading:
    """A sub-heading (``###``)."""

    text: str


@dataclass(frozen=True)
class Figure:
    """A PNG figure: its path relative to the report folder, caption and bytes."""

    path: str
    caption: str
    png: bytes = field(repr=False)


@dataclass(frozen=True)
class Table:
    """A table as GitHub-flavoured Markdown (converted for the HTML), and the generated
    sentences among its cells."""

    markdown: str
    sentences: tuple[Sentence, ...] = ()


@dataclass(frozen=True)
class Code:
    """Preformatted text."""

    text: str


Block = Paragraph | Heading | Figure | Table | Code


@dataclass(frozen=True)
class KeyFinding:
    """One key finding on the report's first page: its generated sentence and the section it
    summarises (``key``: the anchor, ``title``: the section's title)."""

    sentence: Sentence
    key: str
    title: str


@dataclass
class Section:
    """One report section: a title, blocks in order, and the stage's status and run time.

    Attributes
    ----------
    key : str
        Stage key (HTML anchor, key in ``summary.json``).
    title : str
        Numbered title ("3. Trim vs ice time ...").
    blocks : list of Block
    status : str
        "ok", "failed", "skipped", "interrupted" or "not run".
    seconds : float
        Wall-clock time of the stage [s].
    """

    key: str
    title: str
    blocks: list[Block] = field(default_factory=list)
    status: str = "ok"
    seconds: float = 0.0

    def p(self, *parts: str | Sentence) -> None:
        """Append a paragraph of literal text and generated sentences."""
        self.blocks.append(Paragraph(tuple(parts)))

    def h3(self, text: str) -> None:
        """Append a sub-heading."""
        self.blocks.append(Heading(text))

    def fig(self, path: str, caption: str, png: bytes) -> None:
        """Append a figure (``path`` relative to the report folder)."""
        self.blocks.append(Figure(path, caption, png))

    def table(self, markdown: str, sentences: Sequence[Sentence] = ()) -> None:
        """Append a Markdown table (``sentences``: the generated ones among its cells)."""
        self.blocks.append(Table(markdown, tuple(sentences)))

    def markdown(self, md: str) -> None:
        """Append a module's ready-made Markdown: its tables as tables, each other line as a
        paragraph (``#`` lines as sub-headings)."""
        buf: list[str] = []
        kind = ""

        def flush() -> None:
            if buf:
                text = "\n".join(buf)
                if kind == "table":
                    self.table(text + "\n")
                else:
                    self.p(" ".join(x.strip() for x in buf))
            buf.clear()

        for line in md.splitlines():
            if not line.strip():
                flush()
                kind = ""
                continue
            if line.startswith("#"):
                flush()
                self.h3(line.lstrip("#").strip())
                kind = ""
                continue
            k = "table" if line.lstrip().startswith("|") else "text"
            if k != kind or k == "text":
                flush()
                kind = k
            buf.append(line)
        flush()

    def pre(self, text: str) -> None:
        """Append preformatted text."""
        self.blocks.append(Code(text))

    @property
    def sentences(self) -> tuple[Sentence, ...]:
        """Every generated sentence of the section's paragraphs and tables, in order."""
        return tuple(s for b in self.blocks if isinstance(b, (Paragraph, Table))
                     for s in b.sentences)


def _inline(text: str) -> str:
    t = html.escape(text)
    t = re.sub(r"\*\*(.+?)\*\*", r"<strong>\1</strong>", t)
    t = re.sub(r"(?<![\w*])\*(\S(?:.*?\S)?)\*(?![\w*])", r"<em>\1</em>", t)
    t = re.sub(r"`(.+?)`", r"<code>\1</code>", t)
    t = re.sub(r"\[([^\]]+)\]\((#[\w-]+|https?://[^)\s]+)\)", r"<a href='\2'>\1</a>", t)
    return t


def _md_table_to_html(md: str) -> str:
    lines = [ln for ln in md.strip().splitlines() if ln.strip().startswith("|")]
    if len(lines) < 2:
        return f"<pre>{html.escape(md)}</pre>"

    def cells(ln: str) -> list[str]:
        return [c.strip() for c in ln.strip().strip("|").split("|")]

    head = "".join(f"<th>{_inline(c)}</th>" for c in cells(lines[0]))
    body = "".join("<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in cells(ln)) + "</tr>"
                   for ln in lines[2:])
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def render_markdown(title: str, intro: Iterable[str | Sentence],
                    sections: Sequence[Section], findings: Sequence[KeyFinding] = (),
                    appendix_from: str | None = None) -> str:
    """The report as Markdown (figures linked by relative path).

    Parameters
    ----------
    title
        Document title.
    intro
        The introduction paragraph's parts.
    sections
        In order.
    findings
        The key findings, shown first, each linked to its section.
    appendix_from
        Key of the first section of the appendix (a heading "Appendix" goes before it).

    Returns
    -------
    str
    """
    out = [f"# {title}", ""]
    if findings:
        out += ["## Key findings", ""]
        out += [f"{i}. {f.sentence.text} ([{f.title}](#{f.key}))"
                for i, f in enumerate(findings, start=1)]
        out.append("")
    out += [Paragraph(tuple(intro)).text, ""]
    for s in sections:
        if s.key == appendix_from:
            out += ["# Appendix: reference material", ""]
        out += [f"<a id=\"{s.key}\"></a>", "", f"## {s.title}", ""]
        if s.status != "ok":
            out += [f"**Stage {s.status}.**", ""]
        for b in s.blocks:
            if isinstance(b, Paragraph):
                out += [b.text, ""]
            elif isinstance(b, Heading):
                out += [f"### {b.text}", ""]
            elif isinstance(b, Figure):
                out += [f"![{b.caption}]({b.path})", "", f"*{b.caption}*", ""]
            elif isinstance(b, Table):
                out += [b.markdown.rstrip(), ""]
            elif isinstance(b, Code):
                out += ["```", b.text.rstrip(), "```", ""]
    return "\n".join(out)


_CSS = ("body{font-family:system-ui,Segoe UI,Helvetica,Arial,sans-serif;max-width:1100px;"
        "margin:2em auto;padding:0 1em;color:#1d2330;line-height:1.45}"
        "h1{color:#1f3b73}h2{border-bottom:2px solid #d0d7e2;padding-bottom:.2em;"
        "margin-top:2em;color:#1f3b73}table{border-collapse:collapse;margin:1em 0;"
        "font-size:.88em}td,th{border:1px solid #c9d1dd;padding:3px 7px;text-align:left}"
        "th{background:#eef2f8}figure{margin:1.2em 0}img{max-width:100%;border:1px solid "
        "#e3e7ee}figcaption{font-style:italic;color:#555}pre{background:#f5f7fa;padding:.6em;"
        "overflow-x:auto}.status{background:#fde8e8;border-left:4px solid #d9534f;"
        "padding:.5em}nav li{margin:.15em 0}"
        ".findings{background:#eef4fb;border-left:5px solid #1f3b73;padding:.3em 1.2em .6em;"
        "margin:.6em 0 1em}.findings h2{margin-top:.3em;border:none}.findings li{margin:.45em 0;"
        "font-size:1.02em}.findings a.to{font-size:.85em;white-space:nowrap}"
        ".setup{font-size:.9em;color:#444}h1{margin-bottom:.3em}h1.appendix{margin-top:2.5em;"
        "border-top:3px solid #1f3b73;padding-top:.4em}.nav-appendix{margin:.3em 0 0;"
        "font-weight:bold}nav ul{columns:2;margin:.3em 0}")


def render_html(title: str, intro: Iterable[str | Sentence],
                sections: Sequence[Section], findings: Sequence[KeyFinding] = (),
                appendix_from: str | None = None) -> str:
    """The report as one self-contained HTML page (figures embedded as base64 PNG).

    Parameters
    ----------
    title
        Document title.
    intro
        The introduction paragraph's parts.
    sections
        In order.
    findings
        The key findings, shown first, each linked to its section.
    appendix_from
        Key of the first section of the appendix (a heading "Appendix" goes before it).

    Returns
    -------
    str
    """
    parts = [f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>"
             f"{html.escape(title)}</title><style>{_CSS}</style></head><body>",
             f"<h1>{html.escape(title)}</h1>"]
    if findings:
        parts.append("<section class='findings' id='key-findings'><h2>Key findings</h2><ol>"
                     + "".join(f"<li>{_inline(f.sentence.text)} <a class='to' href='#{f.key}'>"
                               f"&rarr;&nbsp;{html.escape(f.title)}</a></li>" for f in findings)
                     + "</ol></section>")
    parts.append(f"<p class='setup'>{_inline(Paragraph(tuple(intro)).text)}</p><nav><ul>")
    for s in sections:
        if s.key == appendix_from:
            parts.append("</ul><p class='nav-appendix'>Appendix: reference material</p><ul>")
        parts.append(f"<li><a href='#{s.key}'>{html.escape(s.title)}</a>"
                     f"{'' if s.status == 'ok' else ' (' + s.status + ')'}</li>")
    parts.append("</ul></nav>")
    for s in sections:
        if s.key == appendix_from:
            parts.append("<h1 class='appendix'>Appendix: reference material</h1>")
        parts.append(f"<h2 id='{s.key}'>{html.escape(s.title)}</h2>")
        if s.status != "ok":
            parts.append(f"<p class='status'>Stage {html.escape(s.status)}.</p>")
        for b in s.blocks:
            if isinstance(b, Paragraph):
                parts.append(f"<p>{_inline(b.text)}</p>")
            elif isinstance(b, Heading):
                parts.append(f"<h3>{html.escape(b.text)}</h3>")
            elif isinstance(b, Figure):
                data = base64.b64encode(b.png).decode("ascii")
                parts.append(f"<figure><img alt='{html.escape(b.caption)}' "
                             f"src='data:image/png;base64,{data}'><figcaption>"
                             f"{html.escape(b.caption)}</figcaption></figure>")
            elif isinstance(b, Table):
                parts.append(_md_table_to_html(b.markdown))
            elif isinstance(b, Code):
                parts.append(f"<pre>{html.escape(b.text)}</pre>")
    parts.append("</body></html>")
    return "\n".join(parts)
