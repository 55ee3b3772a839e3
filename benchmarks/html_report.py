"""The benchmark report as one self-contained HTML page (``uuv-bench report DIR --html``).

The page is made from the Markdown report (:func:`benchmarks.report.build_report`), the same
tables and sentences from the same records, reordered for a reader: the verdict, the headline
tables (the verdict by vehicle, staged against simultaneous, the square plans, the closing
flights), the figures, then the details (statistics, the per-stage tables, profiles, costs, and
the provenance of the records). Figures are embedded as ``data:`` URIs and the style sheet is
inline, so the page needs no network and no other file: it can be mailed or archived alone.

Markdown is turned into HTML by Python-Markdown (its ``tables`` extension), written once.
"""

from __future__ import annotations

import base64
import html
import re
from collections.abc import Sequence
from pathlib import Path

from uuv_envs.fileio import atomic_write_text

__all__ = ["HEADLINE", "split_sections", "render_html", "write_html"]

#: Sections shown first, in this order (titles as in the Markdown report, matched by prefix).
HEADLINE: tuple[str, ...] = (
    "Verdict",
    "The verdict by vehicle",
    "Staged against simultaneous",
    "The square plans",
    "Performance comparison",
)
_FIGURES = "Figures"

_CSS = """
body { font: 14px/1.45 system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; margin: 0 auto; max-width: 1200px;
       padding: 1em 2em 4em; color: #1b1b1b; }
h1 { font-size: 1.7em; margin-bottom: 0.2em; }
h2 { font-size: 1.3em; border-bottom: 1px solid #ccc; padding-bottom: 0.2em; margin-top: 2em; }
h3 { font-size: 1.1em; margin-top: 1.6em; }
.verdict { background: #f3f7fb; border-left: 4px solid #3b6ea5; padding: 0.4em 1.2em; }
.verdict li { margin: 0.2em 0; }
.table-wrap { overflow-x: auto; margin: 0.6em 0 1.2em; border: 1px solid #ddd; }
table { border-collapse: collapse; font-size: 12px; }
th, td { padding: 3px 8px; border-bottom: 1px solid #eee; text-align: left; vertical-align: top; }
th { white-space: nowrap; }
td { min-width: 4em; max-width: 44em; }
th { background: #f6f6f6; position: sticky; top: 0; }
tr:hover td { background: #fafafa; }
figure { margin: 1.2em 0; }
figure img { max-width: 100%; height: auto; border: 1px solid #eee; }
figcaption { font-size: 12px; color: #555; }
code { background: #f4f4f4; padding: 0 3px; border-radius: 3px; font-size: 12px; }
nav ul { columns: 2; font-size: 13px; }
"""


def split_sections(markdown_text: str) -> tuple[str, list[tuple[str, str]]]:
    """The text before the first ``## `` heading and the ``(title, body)`` of each ``## `` section."""
    parts = re.split(r"^## (.+)$", markdown_text, flags=re.M)
    head, rest = parts[0], parts[1:]
    return head, [(rest[i].strip(), rest[i + 1]) for i in range(0, len(rest), 2)]


def _to_html(markdown_text: str) -> str:
    import markdown

    return markdown.markdown(markdown_text, extensions=["tables"], output_format="html")


def _embed_images(body: str, root: Path) -> str:
    """Every ``<img src="x.png">`` of a file beside the report as a ``data:`` URI in a captioned figure."""
    def repl(m: re.Match[str]) -> str:
        src, alt = html.unescape(m.group("src")), html.unescape(m.group("alt") or "")
        path = root / src
        if "/" in src or not path.is_file():
            return m.group(0)
        data = base64.b64encode(path.read_bytes()).decode("ascii")
        return (f'<figure><img src="data:image/png;base64,{data}" alt="{html.escape(alt)}">'
                f"<figcaption>{html.escape(src)}</figcaption></figure>")

    pattern = r'<p>\s*<img alt="(?P<alt>[^"]*)" src="(?P<src>[^"]+)"\s*/?>\s*</p>'
    return re.sub(pattern, repl, body)


def _wrap_tables(body: str) -> str:
    return body.replace("<table>", '<div class="table-wrap"><table>').replace("</table>", "</table></div>")


def _anchor(title: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", title.lower()).strip("-")


def render_html(markdown_text: str, root: Path, *, title: str = "Benchmark report") -> str:
    """The HTML page of a Markdown report whose figures lie in ``root`` (module docstring for the order)."""
    head, sections = split_sections(markdown_text)
    # the head's own '# title' line, then what it says about the runs and their provenance
    head_lines = [ln for ln in head.splitlines() if not ln.startswith("# ")]
    about = "\n".join(ln for ln in head_lines if not ln.startswith("* ") and not ln.startswith("**Warning"))
    provenance = "\n".join(ln for ln in head_lines if ln.startswith("* ") or ln.startswith("**Warning"))

    def pick(prefix: str) -> list[tuple[str, str]]:
        return [s for s in sections if s[0].startswith(prefix)]

    first: list[tuple[str, str]] = [s for p in HEADLINE for s in pick(p)]
    figures = pick(_FIGURES)
    details = [s for s in sections if s not in first and s not in figures]
    details.append(("Provenance of the records", provenance))
    order: Sequence[tuple[str, str, str]] = (
        [("h", t, b) for t, b in first] + [("h", t, b) for t, b in figures] + [("d", t, b) for t, b in details]
    )
    toc = "".join(f'<li><a href="#{_anchor(t)}">{html.escape(t)}</a></li>' for _, t, _ in order)
    out = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{html.escape(title)}</title><style>{_CSS}</style></head><body>",
        f"<h1>{html.escape(title)}</h1>",
        _to_html(about),
        f"<nav><ul>{toc}</ul></nav>",
    ]
    details_started = False
    for kind, t, body in order:
        if kind == "d" and not details_started:
            out.append('<h2 id="details">Details</h2>')
            details_started = True
        level = "h3" if kind == "d" else "h2"
        inner = _wrap_tables(_embed_images(_to_html(body), root))
        cls = ' class="verdict"' if t == HEADLINE[0] else ""
        out.append(f'<section id="{_anchor(t)}"{cls}><{level}>{html.escape(t)}</{level}>{inner}</section>')
    out.append("</body></html>")
    return "\n".join(out)


def write_html(root: str | Path, markdown_text: str) -> Path:
    """Write ``root/summary.html`` from the Markdown report (atomically) and return its path."""
    root = Path(root)
    return atomic_write_text(root / "summary.html", render_html(markdown_text, root))
