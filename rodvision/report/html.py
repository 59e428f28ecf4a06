"""One self-contained HTML page: text, tables and figures embedded as base64 PNG."""

import base64
from html import escape

STYLE = """
body { font-family: Georgia, serif; max-width: 60em; margin: 2em auto; padding: 0 1em; line-height: 1.45; }
h1 { font-size: 1.6em; } h2 { font-size: 1.25em; margin-top: 2em; }
table { border-collapse: collapse; margin: 1em 0; font-size: 0.92em; }
th, td { border: 1px solid #bbb; padding: 0.3em 0.6em; text-align: left; vertical-align: top; }
th { background: #eee; }
td.agrees { background: #e6f4e6; } td.differs { background: #fbe9e7; } td.unknown { background: #f4f4f4; }
figure { margin: 2em 0; } figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.92em; } .missing { color: #a33; }
"""


def paragraph(text, css_class=None):
    """A ``<p>`` of plain text (escaped)."""
    attribute = f' class="{css_class}"' if css_class else ""
    return f"<p{attribute}>{escape(text)}</p>"


def heading(text, level=2):
    """An ``<h2>`` (or other level) of plain text."""
    return f"<h{level}>{escape(text)}</h{level}>"


def table(header, rows, cell_classes=None):
    """An HTML table of plain-text cells.

    Parameters
    ----------
    header : sequence of str
    rows : sequence of sequence of str
    cell_classes : sequence of sequence of str, optional
        A CSS class per cell ("" for none), same shape as ``rows``.
    """
    head = "".join(f"<th>{escape(str(cell))}</th>" for cell in header)
    body = []
    for r, row in enumerate(rows):
        cells = []
        for c, cell in enumerate(row):
            css = cell_classes[r][c] if cell_classes else ""
            attribute = f' class="{css}"' if css else ""
            cells.append(f"<td{attribute}>{escape(str(cell))}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def figure(figure_id, png_bytes, caption):
    """A ``<figure>`` with the PNG embedded as a data URI and a plain-text caption."""
    data = base64.b64encode(png_bytes).decode("ascii")
    return (f'<figure id="{escape(figure_id)}"><img alt="{escape(figure_id)}" src="data:image/png;base64,{data}">'
            f"<figcaption>{escape(caption)}</figcaption></figure>")


def page(title, blocks):
    """The whole HTML document: ``title`` and the blocks (HTML strings) in order."""
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{escape(title)}</title><style>{STYLE}</style></head><body>"
            f"<h1>{escape(title)}</h1>" + "\n".join(blocks) + "</body></html>\n")
