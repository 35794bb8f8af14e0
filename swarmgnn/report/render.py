"""Fill the report templates (`templates/report.html.j2`, `templates/report.md.j2`, shipped in the
package and read with importlib.resources) with a `Page`."""

from __future__ import annotations

import re
from importlib import resources

import jinja2

from swarmgnn.report.page import Page

HTML_TEMPLATE = "report.html.j2"
MARKDOWN_TEMPLATE = "report.md.j2"


def _load_template(name: str) -> str:
    return resources.files("swarmgnn.report").joinpath("templates", name).read_text(encoding="utf-8")


def md_cell(text: object) -> str:
    """A Markdown table cell: `|` escaped, line breaks as spaces."""
    return str(text).replace("|", "\\|").replace("\n", " ")


def md_row(cells: list[str], bold: bool) -> str:
    """The cells of one Markdown table row, joined (each in bold for an emphasized row)."""
    shown = [f"**{md_cell(cell)}**" if bold else md_cell(cell) for cell in cells]
    return " | ".join(shown)


def _environment(autoescape: bool) -> jinja2.Environment:
    env = jinja2.Environment(
        loader=jinja2.FunctionLoader(_load_template),
        autoescape=autoescape,
        trim_blocks=True,
        lstrip_blocks=True,
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
    )
    env.filters["md_cell"] = md_cell
    env.filters["md_row"] = md_row
    return env


def render_html(page: Page) -> str:
    """The page as one self-contained HTML document (text autoescaped, images as data: URIs)."""
    return _environment(autoescape=True).get_template(HTML_TEMPLATE).render(page=page)


def render_markdown(page: Page) -> str:
    """The page as Markdown, its images referenced in `page.files_dir` beside it."""
    text = _environment(autoescape=False).get_template(MARKDOWN_TEMPLATE).render(page=page)
    # The templates' blocks leave runs of blank lines, which Markdown reads as one.
    return re.sub(r"\n{3,}", "\n\n", text).strip() + "\n"
