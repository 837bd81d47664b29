"""Tables: the one renderer of every table gyroctl writes (Markdown, reST, CSV).

A table is a header and rows of cells. Numbers and missing values are formatted by
:func:`cell_text` (Markdown and reST) and :func:`csv_cell` (CSV, exact); the three
writers escape what their format would read as markup. The comparison and Monte
Carlo reports, the reproduction report, the docs pages generated from them and the
documentation's benchmark tables all use these functions.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Sequence

__all__ = ["MISSING", "cell_text", "fixed_cell", "csv_cell", "csv_text", "markdown_table",
           "markdown_records", "markdown_escape", "rst_escape", "rst_list_table"]

#: How a missing value reads in a Markdown or reST table (not "-": reST reads a
#: cell "- " as a bullet list).
MISSING = "n/a"


def cell_text(value: object, float_format: str = "{:.4g}") -> str:
    """A cell as text: ``None`` as :data:`MISSING`, booleans as ``true``/``false``,
    floats by ``float_format``, anything else by ``str``.

    Parameters
    ----------
    value : object
        The cell's value.
    float_format : str
        Format of a float (default four significant digits).

    Returns
    -------
    str

    Examples
    --------
    >>> cell_text(None), cell_text(True), cell_text(0.000123456)
    ('n/a', 'true', '0.0001235')
    """
    if value is None:
        return MISSING
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return float_format.format(value)
    return str(value)


def fixed_cell(value: float | None, width: int, digits: int = 3) -> str:
    """A number right-aligned in ``width`` characters to ``digits`` significant digits,
    ``-`` when missing: a cell of the fixed-width tables printed on a terminal.

    Parameters
    ----------
    value : float or None
        The number.
    width : int
        Characters.
    digits : int
        Significant digits.

    Returns
    -------
    str

    Examples
    --------
    >>> fixed_cell(3.14159, 7), fixed_cell(None, 3)
    ('   3.14', '  -')
    """
    if value is None:
        return f"{'-':>{width}}"
    return f"{value:>{width}.{digits}g}"


def csv_cell(value: object) -> object:
    """A CSV cell: exact (``repr``) floats, empty for ``None``, ``true``/``false``.

    Parameters
    ----------
    value : object
        The cell's value.

    Returns
    -------
    object
    """
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return value


def _columns(rows: Sequence[dict], columns: Sequence[str] | None) -> list[str]:
    """The column order of a table of records: ``columns``, else the first row's keys."""
    return list(columns if columns is not None else (rows[0] if rows else []))


def csv_text(rows: Sequence[dict], columns: Sequence[str] | None = None) -> str:
    """Rows of ``{column: value}`` as CSV text with a header line.

    Parameters
    ----------
    rows : sequence of dict
        The rows.
    columns : sequence of str, optional
        Column order (default the first row's keys).

    Returns
    -------
    str
    """
    columns = _columns(rows, columns)
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    for r in rows:
        writer.writerow({k: csv_cell(r.get(k)) for k in columns})
    return buf.getvalue()


def markdown_escape(text: str) -> str:
    """Escape what Markdown would read as markup in a table cell or running text.

    Parameters
    ----------
    text : str
        Plain text.

    Returns
    -------
    str
    """
    return text.replace("|", "\\|").replace("*", "\\*").replace("\n", " ")


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> list[str]:
    """A Markdown (GitHub) table, one line per row; cells by :func:`cell_text`.

    Parameters
    ----------
    header : sequence of str
        Column titles.
    rows : sequence of sequence
        The cells.

    Returns
    -------
    list of str

    Examples
    --------
    >>> markdown_table(["a", "b"], [[1.0, None]])
    ['| a | b |', '|---|---|', '| 1 | n/a |']
    """
    out = ["| " + " | ".join(markdown_escape(str(h)) for h in header) + " |",
           "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(markdown_escape(cell_text(c)) for c in row) + " |" for row in rows]
    return out


def markdown_records(rows: Sequence[dict], columns: Sequence[str] | None = None) -> list[str]:
    """Rows of ``{column: value}`` as a Markdown table (:func:`markdown_table`).

    Parameters
    ----------
    rows : sequence of dict
        The rows.
    columns : sequence of str, optional
        Column order (default the first row's keys).

    Returns
    -------
    list of str
    """
    columns = _columns(rows, columns)
    return markdown_table(columns, [[r.get(k) for k in columns] for r in rows])


def rst_escape(text: str) -> str:
    """Escape the characters reST would read as markup in running text.

    Parameters
    ----------
    text : str
        Plain text.

    Returns
    -------
    str
    """
    out = text.replace("\\", "\\\\")
    for ch in ("*", "`", "|", "_"):
        out = out.replace(ch, "\\" + ch)
    return out


def rst_list_table(header: Sequence[str] | None, rows: Sequence[Sequence[object]], *,
                   title: str = "", widths: Sequence[int] | None = None,
                   escape: bool = True) -> list[str]:
    """A reST ``list-table``; cells by :func:`cell_text`, an empty cell as an escaped space.

    Parameters
    ----------
    header : sequence of str or None
        Column titles (None: no header row).
    rows : sequence of sequence
        The cells.
    title : str, optional
        The table's title.
    widths : sequence of int, optional
        Relative column widths.
    escape : bool
        Escape markup in the cells (:func:`rst_escape`), except in cells that start
        bold or literal markup (two asterisks or two backquotes), which are kept as
        written. False: the cells are reST already.

    Returns
    -------
    list of str
    """
    out = [f".. list-table:: {title}".rstrip(), f"   :header-rows: {1 if header else 0}"]
    if widths:
        out.append("   :widths: " + " ".join(str(w) for w in widths))
    out.append("")
    for row in ([list(header)] if header else []) + [list(r) for r in rows]:
        for j, value in enumerate(row):
            text = cell_text(value)
            if escape and not text.startswith(("**", "``")):
                text = rst_escape(text)
            lines = text.split("\n")
            out.append(("   * - " if j == 0 else "     - ") + (lines[0] or "\\ "))
            out += ["       " + line for line in lines[1:]]
    out.append("")
    return out
