"""The files of a datasheet: JSON, Markdown, a self-contained HTML page and the figures.

Written as every study is (:mod:`gyroctl.report.studies`): the folder is checked for
the whole set before any run (:func:`datasheet_files` with
:func:`~gyroctl.report.files.check_outputs`), every file is rendered in memory,
then all are written atomically. The HTML page embeds its figures as base64 PNG and
loads nothing from elsewhere.
"""

from __future__ import annotations

import base64
import html
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .. import _checks
from ..allan import arw_to_deg_per_sqrt_h
from ..config import scenario_to_toml
from ..studies.datasheet import BASELINE, ROWS
from ..units import rate_to_deg_per_s
from .figures import allan_figure, bode_figure
from .files import check_outputs, png_bytes, write_named
from .tables import cell_text, markdown_escape, markdown_table

if TYPE_CHECKING:  # pragma: no cover
    from ..studies.datasheet import Datasheet

__all__ = ["datasheet_files", "write_datasheet", "datasheet_text", "datasheet_markdown",
           "datasheet_html", "datasheet_figures", "scale_factor_figure", "number_text",
           "specification_table"]

#: The figures, by file name: Allan deviation, Bode plot, Omega_hat against Omega.
FIGURES = ("datasheet_allan.png", "datasheet_bode.png", "datasheet_scale_factor.png")
_FILES = ("datasheet.json", "datasheet.md", "datasheet.html", *FIGURES,
          "datasheet_scenario.toml", "datasheet_bandwidth_scenario.toml")
_CAPTIONS = {
    "datasheet_allan.png": "Allan deviation of each law's rate estimate (dashed: the "
                           "fitted -1/2 line; dotted: the information floor, the least "
                           "deviation any unbiased estimator reaches on the law's own "
                           "record)",
    "datasheet_bode.png": "Frequency response of the rate estimate to a small sinusoidal "
                          "rate (the continuous-time law, noise off)",
    "datasheet_scale_factor.png": "Omega_hat against Omega at the scale-factor rates with "
                                  "the least-squares line, and the residuals in % of full "
                                  "scale",
}


def datasheet_files(out: str | os.PathLike) -> list[Path]:
    """The files :func:`write_datasheet` writes into ``out``.

    Parameters
    ----------
    out : path
        The output folder.

    Returns
    -------
    list of Path
    """
    return [Path(out) / name for name in _FILES]


# ------------------------------------------------------------------ figures

def _no_data(ax, text: str) -> None:
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes, wrap=True)
    ax.set_axis_off()


def _no_data_figure(figsize: tuple[float, float], text: str):
    """A figure of one blank axes saying ``text``: what stands for a study with no run."""
    # deferred: matplotlib (0.7 s), loaded only to draw
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="tight")
    _no_data(fig.subplots(), text)
    return fig


def _allan_figure(sheet: Datasheet):
    if not sheet.allan.results:
        return _no_data_figure((7, 4.5), "no Allan run completed")
    fig = allan_figure(sheet.allan.results, title=f"Allan deviation of the rate estimate "
                       f"({sheet.scenario.name}, {sheet.scenario.disturbance.temperature:g} K)",
                       bias=sheet.allan.bias_instability)
    ax = fig.axes[0]
    per_unit = arw_to_deg_per_sqrt_h(1.0)  # deg/sqrt(h) per rad/sqrt(s)
    floors = {law: sheet.values[law]["arw_floor_deg_per_sqrt_h"] for law in sheet.allan.results
              if sheet.values[law]["arw_floor_deg_per_sqrt_h"] is not None}
    # Each law's floor is computed on its own run's record: where they agree to the
    # three digits of the legend, one line stands for all of them.
    shown = {f"{v:.3g}" for v in floors.values()}
    for law, floor in floors.items():
        tau = sheet.allan.results[law].tau_s
        label = (f"floor {floor:.3g} deg/sqrt(h)" if len(shown) == 1
                 else f"{law}: floor {floor:.3g} deg/sqrt(h)")
        ax.loglog(tau, floor / per_unit / np.sqrt(tau), ls=":", lw=1.2, label=label,
                  **({"color": "k"} if len(shown) == 1 else {}))
        if len(shown) == 1:
            break
    if floors:
        ax.legend(fontsize="small")
    return fig


def _bode_figure(sheet: Datasheet):
    if not sheet.bandwidth.responses:
        return _no_data_figure((7, 6), "no bandwidth run completed")
    return bode_figure(sheet.bandwidth.responses, title=f"Rate estimate: frequency "
                       f"response ({sheet.scenario.name}, continuous law, noise off)")


def scale_factor_figure(sheet: Datasheet):
    """``Omega_hat`` against ``Omega`` per column with its fitted line, and the residuals.

    Parameters
    ----------
    sheet : Datasheet
        From :func:`gyroctl.studies.datasheet.datasheet`.

    Returns
    -------
    Figure
    """
    # deferred: matplotlib (0.7 s), loaded only to draw
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 6.5), layout="tight")
    top, bottom = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    drawn = False
    for name, sf in sheet.scale_factor.items():
        if "slope" not in sf:
            continue
        drawn = True
        rates = np.array(sf["rates_rad_s"])
        est = np.array(sf["estimates_rad_s"])
        x = [rate_to_deg_per_s(v) for v in rates]
        label = f"{name} (on the {sf['record']} runs)" if name == BASELINE else name
        (pts,) = top.plot(x, [rate_to_deg_per_s(v) for v in est], "o", ms=5,
                          mfc="none" if name == BASELINE else None, label=label)
        line = sf["slope"] * rates + sf["intercept_rad_s"]
        top.plot(x, [rate_to_deg_per_s(v) for v in line], "-", lw=0.8, color=pts.get_color(),
                 label=f"{name}: slope - 1 = {sf['slope'] - 1:.3g}")
        bottom.plot(x, np.array(sf["residuals_rad_s"]) / sf["range_rad_s"] * 100.0, "o-",
                    ms=4, lw=0.8, color=pts.get_color(),
                    mfc="none" if name == BASELINE else None)
    if not drawn:
        _no_data(top, "no law's scale-factor runs completed")
        bottom.set_axis_off()
        return fig
    top.set_ylabel("Omega_hat (deg/s)")
    top.set_title(f"Scale factor ({sheet.scenario.name}, "
                  f"{sheet.scenario.disturbance.temperature:g} K)")
    top.grid(True, alpha=0.3)
    top.legend(fontsize="small")
    bottom.set_xlabel("input rate Omega (deg/s)")
    bottom.set_ylabel("residual (% FS)")
    bottom.grid(True, alpha=0.3)
    return fig


def datasheet_figures(sheet: Datasheet) -> dict[str, bytes]:
    """The figures as PNG bytes, by file name (:data:`FIGURES`).

    Parameters
    ----------
    sheet : Datasheet
        From :func:`gyroctl.studies.datasheet.datasheet`.

    Returns
    -------
    dict of str to bytes
    """
    return {"datasheet_allan.png": png_bytes(_allan_figure(sheet)),
            "datasheet_bode.png": png_bytes(_bode_figure(sheet)),
            "datasheet_scale_factor.png": png_bytes(scale_factor_figure(sheet))}


# ------------------------------------------------------------------ the page's content

def number_text(v: float | None) -> str:
    """A datasheet's number: four significant digits, an exponent for very large or
    very small values, ``-`` for ``None``.

    Parameters
    ----------
    v : float or None
        The value.

    Returns
    -------
    str

    Examples
    --------
    >>> number_text(0.5), number_text(123456.0), number_text(None)
    ('0.5', '1.235e+05', '-')
    """
    if v is None:
        return "-"
    if v != 0.0 and (abs(v) >= 1e5 or abs(v) < 1e-3):
        return f"{v:.3e}"
    return cell_text(v)



def specification_table(sheet: Datasheet, missing: str = "-", no_unit: str = ""
                        ) -> tuple[list[str], list[list[str]], list[str]]:
    """The specification table: header, rows (one per row of :data:`ROWS`) and notes.

    Parameters
    ----------
    sheet : Datasheet
        From :func:`gyroctl.studies.datasheet.datasheet`.
    missing : str
        A cell without a value: ``"<missing> [k]"``, ``k`` the number of its note
        (the reason), counted from 1, one note per distinct reason or caveat. A value
        with a caveat (:attr:`Datasheet.caveats`) reads ``"<value> [k]"``.
    no_unit : str
        The unit cell of a row without a unit.

    Returns
    -------
    header : list of str
        ``row``, ``unit``, the laws and the baseline.
    rows : list of list of str
        Values by :func:`number_text`.
    notes : list of str
        The reasons and caveats, in the order of their numbers.
    """
    notes: list[str] = []
    seen: dict[str, int] = {}

    def mark(note: str) -> str:
        if note not in seen:
            notes.append(note)
            seen[note] = len(notes)
        return f"[{seen[note]}]"

    rows = []
    for row in ROWS:
        cells = [row.name, row.unit or no_unit]
        for c in sheet.columns:
            v = sheet.values[c][row.key]
            if v is None:
                cells.append(f"{missing} {mark(sheet.reasons[c][row.key])}")
            elif row.key in sheet.caveats[c]:
                cells.append(f"{number_text(v)} {mark(sheet.caveats[c][row.key])}")
            else:
                cells.append(number_text(v))
        rows.append(cells)
    header = ["row", "unit", *sheet.laws, f"{BASELINE} (baseline)"]
    return header, rows, notes


def _conditions(sheet: Datasheet) -> list[str]:
    c = sheet.conditions()
    s = sheet.scenario
    p = c["pickoff"]
    pick = ("none" if not s.sensing.active else
            f"position {p['position_density_m_per_sqrt_hz']:g} m/sqrt(Hz), velocity "
            f"{p['velocity_density_m_s_per_sqrt_hz']:g} m/s/sqrt(Hz), flicker corner "
            f"{p['flicker_corner_hz']:g} Hz, ADC {p['adc_bits']} bits over "
            f"+-{p['adc_full_scale_m']:g} m (held noise: {p['position_noise']:g}, "
            f"{p['velocity_noise']:g})")
    return [
        f"device: the `{s.name}` scenario's plant, reference, gains and start, at "
        f"{c['temperature_k']:g} K: the thermomechanical force ({c['thermomechanical_force']})",
        f"pick-off noise (as the configuration sets it): {pick}",
        "no paper disturbance, no uncertainty (the true plant is the nominal one)",
        f"digital controller: sample time {c['controller_sample_time']:g} time units = "
        f"{c['controller_sample_time_us']:.3g} us ({c['controller_rate_khz']:.4g} kHz), "
        f"engine `{c['engine']}`",
        f"base rate {c['base_rate_deg_s']:.5g} deg/s; the model holds up to "
        f"{c['model_rate_limit_deg_s']:.5g} deg/s; w0 = {c['w0_rad_s']:g} rad/s "
        f"(one time unit is {1e3 / c['w0_rad_s']:g} ms)",
        f"rate runs: {sheet.plan.rates} rates, {sheet.plan.settle:g} time units to settle, "
        f"then averaged over {sheet.plan.window:g}; they share one realisation of the "
        "noise (its seed), so the noise is common to every rate: the line's residuals "
        "show the estimator's own nonlinearity and the noise's share is in the bias",
        f"Allan runs: {c['allan_t_final']:g} time units ({c['allan_t_final_s']:g} s), "
        "started converged, the first 10 % left out"
        + (f" (shortened from {sheet.plan.allan_t_final:g} to the sampled controller's "
           "largest sample count)" if c['allan_t_final'] < sheet.plan.allan_t_final else ""),
        f"bandwidth: {c['bandwidth_conditions']}, "
        f"{len(c['bandwidth_frequencies_hz'] or [])} test frequencies",
        f"baseline: least squares on filtered regressors "
        f"(gyroctl.baseline.least_squares_identify) of the "
        f"{c['baseline_record'] or '(none)'} law's scale-factor records, same windows",
        ("quick plan (`--quick`: fewer rates, shorter runs): for CI and the docs, not a "
         "datasheet" if sheet.quick else "full plan"),
        "wall time: " + ", ".join(f"{k.replace('_', ' ')} {v:.1f} s"
                                  for k, v in c["seconds"].items()),
    ]


def _bias_noise(sheet: Datasheet) -> list[str]:
    out = []
    for law in sheet.laws:
        n = sheet.bias_noise_deg_h(law)
        if n is not None and sheet.values[law]["bias_deg_h"] is not None:
            out.append(f"{law}: {sheet.values[law]['bias_deg_h']:.4g} +- {n:.3g} deg/h")
    return out


def _rate_rows(sheet: Datasheet) -> tuple[list[str], list[list[object]]]:
    cols = [c for c in sheet.columns if "slope" in sheet.scale_factor.get(c, {})]
    header = ["column", "rate (deg/s)", "Omega_hat (deg/s)", "residual (% FS)",
              "drift in window (deg/s)"]
    rows = []
    for c in cols:
        sf = sheet.scale_factor[c]
        drift = sf.get("drift_rad_s") or [None] * len(sf["rates_rad_s"])
        for rate, est, res, d in zip(sf["rates_rad_s"], sf["estimates_rad_s"],
                                     sf["residuals_rad_s"], drift, strict=True):
            rows.append([c, number_text(rate_to_deg_per_s(rate)), f"{rate_to_deg_per_s(est):.8g}",
                         number_text(res / sf["range_rad_s"] * 100.0),
                         "-" if d is None else number_text(rate_to_deg_per_s(d))])
    return header, rows


def _range_lines(sheet: Datasheet) -> list[str]:
    out = []
    for law, r in sheet.ranges.items():
        tried = "; ".join(f"{rate_to_deg_per_s(rate):.5g} deg/s {'pass' if ok else 'fail'} "
                          f"({why})" for rate, ok, why in r["tried"])
        by = {"model": "the model's limit", "tracking": "tracking",
              None: "nothing passed"}[r["limited_by"]]
        out.append(f"{law}: limited by {by}; tried {tried}")
    return out


def _turn_on_lines(sheet: Datasheet) -> list[str]:
    out = []
    for law, on in sheet.turn_on.items():
        if on.get("diverged"):
            out.append(f"{law}: diverged ({on['diverged']})")
        else:
            t = on["turn_on"]
            out.append(f"{law}: final {rate_to_deg_per_s(on['final']):.6g} deg/s, within 1 % "
                       + ("never (before the last 20 %)" if t is None else f"from t = {t:g}"))
    return out


def datasheet_text(sheet: Datasheet) -> str:
    """The table ``gyroctl datasheet`` prints: one line per row, one column per law.

    Parameters
    ----------
    sheet : Datasheet
        From :func:`gyroctl.studies.datasheet.datasheet`.

    Returns
    -------
    str
        A header, the rows (``-`` where a row does not apply, ``*`` after a value
        with a caveat: the reasons and caveats are in the files) and the conditions in
        one line.
    """
    s = sheet.scenario
    width = max(12, *(len(c) for c in sheet.columns))
    names = [f"{row.name} ({row.unit})" if row.unit else row.name for row in ROWS]
    first = max(len(n) for n in names)  # the longest row name sets the first column
    lines = [f"datasheet: {s.name}, {s.disturbance.temperature:g} K, controller sample "
             f"time {s.controller.sample_time:g} ({s.controller.sample_time / s.plant.w0 * 1e6:.3g}"
             f" us){', quick' if sheet.quick else ''}",
             f"  {'row':<{first}}" + "".join(f" {c:>{width}}" for c in sheet.columns)]

    def cell(c: str, key: str) -> str:
        return number_text(sheet.values[c][key]) + ("*" if key in sheet.caveats[c] else "")

    for row, name in zip(ROWS, names, strict=True):
        lines.append(f"  {name:<{first}}"
                     + "".join(f" {cell(c, row.key):>{width}}" for c in sheet.columns))
    lines.append("  (- : does not apply or could not be measured; why: datasheet.md)")
    if any(sheet.caveats[c] for c in sheet.columns):
        lines.append("  (* : measured with a caveat, given in datasheet.md)")
    return "\n".join(lines) + "\n"


def datasheet_markdown(sheet: Datasheet, command: str | None = None) -> str:
    """The datasheet as Markdown, the figures as the PNG files next to it.

    Parameters
    ----------
    sheet : Datasheet
        From :func:`gyroctl.studies.datasheet.datasheet`.
    command : str, optional
        The command that measured it (shown at the top).

    Returns
    -------
    str
    """
    esc = markdown_escape
    header, rows, notes = specification_table(sheet)
    lines = [f"# Datasheet: {esc(sheet.scenario.name)}", ""]
    if command:
        lines += [f"Measured by `{command}`.", ""]
    lines += ["## Conditions", ""] + [f"- {esc(x)}" for x in _conditions(sheet)] + [""]
    lines += ["## Specifications", ""] + markdown_table(header, rows) + [""]
    lines += [f"[{i}] {esc(n)}  " for i, n in enumerate(notes, 1)] + [""]
    noise = _bias_noise(sheet)
    if noise:
        lines += ["Bias at zero rate with the 1-sigma noise of its window (N / sqrt(window)): "
                  + "; ".join(noise) + ".", ""]
    lines += ["## Definitions and what measured each row", ""]
    lines += markdown_table(["row", "definition", "measured by"],
                            [[r.name, r.definition, r.measured_by] for r in ROWS])
    lines += ["", "## Figures", ""]
    for name in FIGURES:
        lines += [f"![{_CAPTIONS[name]}]({name})", "", f"*{esc(_CAPTIONS[name])}*", ""]
    lines += ["## Measurements", "", "### Scale-factor runs", ""]
    h, r = _rate_rows(sheet)
    lines += (markdown_table(h, r) if r else ["(none completed)"]) + ["", "### Range search", ""]
    lines += [f"- {esc(x)}" for x in _range_lines(sheet)] + ["", "### Turn-on runs", ""]
    lines += [f"- {esc(x)}" for x in _turn_on_lines(sheet)]
    return "\n".join(lines) + "\n"


def _html_table(header: list[str], rows: list[list[object]]) -> str:
    e = html.escape
    head = "".join(f"<th>{e(str(h))}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{e(cell_text(c))}</td>" for c in row) + "</tr>"
                   for row in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


_STYLE = ("body{font-family:sans-serif;max-width:70em;margin:2em auto;padding:0 1em}"
          "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;"
          "padding:.25em .6em;text-align:right}td:first-child,th:first-child{text-align:left}"
          "img{max-width:100%}figcaption{font-style:italic}.notes{font-size:.9em}")


def datasheet_html(sheet: Datasheet, figures: dict[str, bytes],
                   command: str | None = None) -> str:
    """The datasheet as one self-contained HTML page: figures embedded as base64 PNG.

    Parameters
    ----------
    sheet : Datasheet
        From :func:`gyroctl.studies.datasheet.datasheet`.
    figures : dict of str to bytes
        :func:`datasheet_figures`.
    command : str, optional
        The command that measured it.

    Returns
    -------
    str
        No external resource: no ``src``/``href`` but ``data:`` URIs.
    """
    e = html.escape
    header, rows, notes = specification_table(sheet)
    parts = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
             f"<title>Datasheet: {e(sheet.scenario.name)}</title>",
             f"<style>{_STYLE}</style></head><body>",
             f"<h1>Datasheet: {e(sheet.scenario.name)}</h1>"]
    if command:
        parts.append(f"<p>Measured by <code>{e(command)}</code>.</p>")
    parts.append("<h2>Conditions</h2><ul>" + "".join(f"<li>{e(x)}</li>"
                                                     for x in _conditions(sheet)) + "</ul>")
    parts.append("<h2>Specifications</h2>" + _html_table(header, rows))
    parts.append('<ol class="notes">' + "".join(f"<li>{e(n)}</li>" for n in notes) + "</ol>")
    noise = _bias_noise(sheet)
    if noise:
        parts.append("<p>Bias at zero rate with the 1-sigma noise of its window (N / "
                     f"sqrt(window)): {e('; '.join(noise))}.</p>")
    parts.append("<h2>Definitions and what measured each row</h2>" + _html_table(
        ["row", "definition", "measured by"],
        [[r.name, r.definition, r.measured_by] for r in ROWS]))
    parts.append("<h2>Figures</h2>")
    for name in FIGURES:
        data = base64.b64encode(figures[name]).decode("ascii")
        parts.append(f'<figure><img alt="{e(_CAPTIONS[name])}" '
                     f'src="data:image/png;base64,{data}"><figcaption>{e(_CAPTIONS[name])}'
                     "</figcaption></figure>")
    parts.append("<h2>Measurements</h2><h3>Scale-factor runs</h3>")
    h, r = _rate_rows(sheet)
    parts.append(_html_table(h, r) if r else "<p>(none completed)</p>")
    parts.append("<h3>Range search</h3><ul>" + "".join(f"<li>{e(x)}</li>"
                                                       for x in _range_lines(sheet)) + "</ul>")
    parts.append("<h3>Turn-on runs</h3><ul>" + "".join(f"<li>{e(x)}</li>"
                                                       for x in _turn_on_lines(sheet)) + "</ul>")
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"


def write_datasheet(out: str | os.PathLike, sheet: Datasheet, *, command: str | None = None,
                    force: bool = False) -> list[Path]:
    """Write a datasheet: ``datasheet.json``, ``.md``, ``.html``, the figures, its scenarios.

    Parameters
    ----------
    out : path
        The output folder; created if needed.
    sheet : Datasheet
        From :func:`gyroctl.studies.datasheet.datasheet`.
    command : str, optional
        The command that measured it (on the pages).
    force : bool
        Whether existing outputs may be overwritten.

    Returns
    -------
    list of Path

    Raises
    ------
    OutputError
        If ``out`` is unusable or (without ``force``) an output exists.
    """
    out = Path(out)
    check_outputs(out, datasheet_files(out), force)
    figures = datasheet_figures(sheet)
    contents: dict[str, str | bytes] = {
        "datasheet.json": _checks.json_text(sheet.to_dict()) + "\n",
        "datasheet.md": datasheet_markdown(sheet, command),
        "datasheet.html": datasheet_html(sheet, figures, command),
        **figures,
        "datasheet_scenario.toml": scenario_to_toml(sheet.scenario),
        "datasheet_bandwidth_scenario.toml": scenario_to_toml(sheet.bandwidth.scenario),
    }
    return write_named(out, contents)

