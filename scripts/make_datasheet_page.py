"""Regenerate the datasheets page of the docs from :func:`gyroctl.datasheet`.

Usage (from the repository root)::

    python scripts/make_datasheet_page.py            # the full plan (gyroctl datasheet)
    python scripts/make_datasheet_page.py --quick    # the quick plan (gyroctl datasheet --quick)

runs :func:`gyroctl.studies.datasheet.datasheet` (every registered law and the
least-squares baseline, under the datasheet's conditions) on each ``-identify``
preset, and on the cases of :data:`EXTRA_CASES` (a preset with a configuration file
of ``examples/``; ``--no-extra`` leaves them out), the same function and the same
numbers as ``gyroctl datasheet --preset P [--config F] [--quick] --out D``, and writes

* ``docs/datasheets.rst``: per preset, the conditions, the specification table (a
  ``-`` cell with the reason in a numbered note), the floors of the seven parameters,
  how the range search ended and the three figures; at the top, the command, the
  plan (quick or full, and its horizons) and the machine it ran on with its load;
* ``docs/datasheets_summary.inc``: the ARW, its floor and the efficiency of every law
  of every preset in one table (``docs/tutorials/datasheet.rst`` includes it);
* ``docs/_static/datasheets/<case>_datasheet.json`` and
  ``<case>_datasheet_{allan,bode,scale_factor}.png`` (``<case>``: the preset, or
  ``<preset>+<configuration's stem>``): the files
  :func:`gyroctl.report.datasheet.write_datasheet` writes (those of ``gyroctl
  datasheet``), the JSON linked from the page and the figures shown on it.

Every file goes to a temporary file next to it and is moved into place. The numbers
are the toolkit's own output; nothing on the page is typed by hand.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import gyroctl
from gyroctl import load_scenario
from gyroctl.information import THETA_NAMES
from gyroctl.report.datasheet import FIGURES, number_text, specification_table, write_datasheet
from gyroctl.report.files import write_atomically
from gyroctl.report.machine import cpu_model
from gyroctl.report.tables import rst_escape, rst_list_table
from gyroctl.sensing import MAX_SAMPLES
from gyroctl.studies.datasheet import datasheet
from gyroctl.units import rate_to_deg_per_s

ROOT = Path(__file__).resolve().parent.parent
PAGE = "datasheets.rst"
#: The ARW, floor and efficiency of every law of every preset, one table (the
#: datasheet tutorial includes it).
SUMMARY = "datasheets_summary.inc"
STATIC = "_static/datasheets"
DEFAULT_PRESETS = ("benchmark-identify", "fei2012-identify")
#: Sections beyond the presets' own: (preset, configuration file from the repository
#: root, what it changes). fei2012-identify's composite gains do not hold at the
#: default 1.5 us from power-on; at 0.5 us every law holds.
EXTRA_CASES = (("fei2012-identify", "examples/controller_0p5us.toml",
                "with a 2 MHz controller (0.5 us), at which every law holds"),)

#: The figures by the file name :func:`write_datasheet` gives them: caption, alt text.
FIGURE_WORDS = {
    "datasheet_allan.png": (
        "Allan deviation of each law's rate estimate: dashed, the fitted -1/2 line; "
        "dotted, the thermomechanical floor.",
        "Log-log plot of the Allan deviation in deg/s against tau in s for each law, with "
        "its fitted -1/2 line and the floor line of each law"),
    "datasheet_bode.png": (
        "Frequency response of the rate estimate to a small sinusoidal rate (the "
        "continuous-time law, noise off).",
        "Bode plot: gain and phase of the rate estimate against frequency in Hz for each "
        "law"),
    "datasheet_scale_factor.png": (
        "Omega_hat against Omega at the scale-factor rates with the least-squares line "
        "(top), and the residuals in % of full scale (bottom).",
        "Two panels: the rate estimate against the input rate in deg/s with fitted lines, "
        "and the residuals in percent of full scale"),
}


#: Four significant digits; an exponent for very large or very small values.
_number = number_text


def _command(preset: str, quick: bool, config: str | None = None) -> str:
    return (f"gyroctl datasheet --preset {preset}"
            f"{f' --config {config}' if config else ''}{' --quick' if quick else ''} "
            "--out sheet")


def _key(preset: str, config: str | None) -> str:
    """A case's name in the page's file names: the preset, with its configuration's."""
    return preset if config is None else f"{preset}+{Path(config).stem}"


def _specifications(sheet) -> list[str]:
    """The specification table; a missing value is ``n/a [k]`` with note ``k``."""
    # not "-": a list-table's "- x" is a list
    header, rows, notes = specification_table(sheet, missing="n/a", no_unit="1")
    lines = rst_list_table(header, rows, title=f"{sheet.scenario.name}: specifications")
    lines += ["Notes:", ""]
    lines += [f"{i}. {rst_escape(n)}" for i, n in enumerate(notes, 1)] + [""]
    return lines


def _conditions(sheet) -> list[str]:
    c = sheet.conditions()
    p = c["pickoff"]
    s = sheet.scenario
    pick = ("none (the preset sets no ``[sensing]`` noise)" if not s.sensing.active else
            f"position {p['position_density_m_per_sqrt_hz']:g} m/√Hz, velocity "
            f"{p['velocity_density_m_s_per_sqrt_hz']:g} m/s/√Hz, flicker corner "
            f"{p['flicker_corner_hz']:g} Hz, ADC {p['adc_bits']} bits over "
            f"±{p['adc_full_scale_m']:g} m")
    plan = sheet.plan
    allan_cut = (f" (the plan asks for {plan.allan_t_final:g}: shortened to the sampled "
                 f"controller's largest sample count, {MAX_SAMPLES:,} samples)"
                 if c["allan_t_final"] < plan.allan_t_final else "")
    freqs = ", ".join(f"{f:.4g}" for f in c["bandwidth_frequencies_hz"] or [])
    return [
        f"* temperature {c['temperature_k']:g} K: the thermomechanical force, "
        f"{c['thermomechanical_force']}",
        f"* pick-off noise: {pick}",
        "* no paper disturbance, no uncertainty (the true plant is the nominal one), a "
        "constant rate",
        f"* digital controller: sample time {c['controller_sample_time']:g} time units "
        f"({c['controller_sample_time_us']:.3g} µs, {c['controller_rate_khz']:.4g} kHz), "
        f"engine ``{c['engine']}``",
        f"* base rate {c['base_rate_deg_s']:.5g} deg/s; the model holds up to "
        f"{c['model_rate_limit_deg_s']:.5g} deg/s; :math:`\\omega_0` = "
        f"{c['w0_rad_s']:g} rad/s (one time unit is {1e3 / c['w0_rad_s']:g} ms)",
        f"* rate runs: {plan.rates} rates over the range, each {plan.settle:g} time units "
        f"to settle and then averaged over {plan.window:g}; {plan.refine} bisection(s) of "
        f"the range; turn-on run {plan.turn_on_t_final:g} time units, noise off",
        f"* Allan runs: {c['allan_t_final']:g} time units ({c['allan_t_final_s']:g} s), "
        f"started converged, the first 10 % left out{allan_cut}",
        f"* bandwidth: {c['bandwidth_conditions']}, at {freqs} Hz",
        f"* baseline: least squares on filtered regressors of the "
        f"{c['baseline_record'] or '(none)'} law's scale-factor records, same windows",
        "* wall time: " + ", ".join(f"{k.replace('_', ' ')} {v:.1f} s"
                                    for k, v in c["seconds"].items()),
    ]


def _floors(sheet) -> list[str]:
    """The floor of every parameter, relative to its truth, at tau = 1 s, per law."""
    rows = []
    for law in sheet.laws:
        comparison = sheet.allan.floors.get(law)
        if comparison is None or comparison.floor is None:
            continue
        rel = comparison.floor.relative_at(1.0)
        rows.append([law, *(_number(rel[k]) if rel[k] is not None else "n/a"
                            for k in THETA_NAMES)])
    if not rows:
        return ["No Allan run gave a floor.", ""]
    lines = ["The floor of each parameter, :math:`\\sigma_{\\min}(1\\,\\text{s})/|\\theta_p|` "
             "on each law's Allan record (``allan.json``'s ``parameter_floor_relative_at_1s``): "
             "the smallest relative spread any unbiased estimator of that parameter reaches "
             "over one second of that record.", ""]
    lines += rst_list_table(["law", *THETA_NAMES], rows,
                            title=f"{sheet.scenario.name}: relative floors at 1 s")
    return lines


def _range_lines(sheet) -> list[str]:
    words = {"model": "the model's limit", "tracking": "tracking", None: "nothing passed"}
    out = []
    for law, r in sheet.ranges.items():
        tried = "; ".join(f"{rate_to_deg_per_s(rate):.5g} deg/s {'pass' if ok else 'fail'}"
                          for rate, ok, _ in r["tried"])
        out.append(f"* {law}: limited by {words[r['limited_by']]} (tried {tried})")
    return out


def _summary(sheets: dict, quick: bool) -> list[str]:
    """ARW, floor and efficiency per preset and law, with the page's provenance."""
    rows = []
    for case, sheet in sheets.items():
        for i, law in enumerate(sheet.laws):
            v, why = sheet.values[law], sheet.reasons[law]
            rows.append([f"``{case}``" if i == 0 else "", law,
                         *(_number(v[k]) if v[k] is not None else "n/a" for k in
                           ("arw_deg_per_sqrt_h", "arw_floor_deg_per_sqrt_h",
                            "arw_efficiency")),
                         sheet.caveats[law].get("arw_efficiency", "")
                         if v["arw_efficiency"] is not None else
                         why.get("arw_deg_per_sqrt_h") or why.get("arw_efficiency", "")])
    lines = [".. Written by scripts/make_datasheet_page.py with docs/datasheets.rst; do not",
             "   edit by hand.", ""]
    lines += rst_list_table(
        ["preset (+ configuration)", "law", "ARW (deg/√h)", "floor (deg/√h)", "efficiency",
         "why none, or its caveat"],
        rows, title="ARW against the thermomechanical floor at 300 K"
        + (" (quick plan)" if quick else ""))
    return lines


def _section(preset: str, sheet, wall: float, config: str | None = None,
             what: str = "") -> list[str]:
    key = _key(preset, config)
    title = f"``{preset}``" + (f" {what}" if what else "")
    lines = [title, "-" * len(title), "",
             f"{gyroctl.PRESETS[preset]}. Measured by "
             f"``{_command(preset, sheet.quick, config)}`` in {wall:.1f} s "
             f"(:download:`datasheet.json <{STATIC}/{key}_datasheet.json>`).", ""]
    if config is not None:
        text = (ROOT / config).read_text(encoding="utf-8").rstrip().splitlines()
        lines += [f"``{config}``::", "", *(f"    {t}".rstrip() for t in text), ""]
    lines += ["Conditions:", ""]
    lines += _conditions(sheet) + [""]
    lines += _specifications(sheet)
    noise = []
    for law in sheet.laws:
        n = sheet.bias_noise_deg_h(law)
        b = sheet.values[law]["bias_deg_h"]
        if n is not None and b is not None:
            noise.append(f"{law} {_number(b)} ± {n:.3g} deg/h")
    if noise:
        lines += ["The bias at zero rate with the 1-σ noise of its averaging window "
                  "(:math:`N/\\sqrt{\\text{window}}`): " + "; ".join(noise) + ".", ""]
    lines += _floors(sheet)
    lines += ["The range search:", ""] + _range_lines(sheet) + [""]
    for name, (caption, alt) in FIGURE_WORDS.items():
        lines += [f".. figure:: {STATIC}/{key}_{name}", f"   :alt: {alt}",
                  "   :width: 100%", "", f"   ``{preset}``{f' {what}' if what else ''}: "
                  f"{caption}", ""]
    return lines


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--presets", default=",".join(DEFAULT_PRESETS))
    p.add_argument("--quick", action="store_true",
                   help="the quick plan (gyroctl datasheet --quick): fewer rates, shorter runs")
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes (default: one per CPU, as gyroctl datasheet)")
    p.add_argument("--docs", type=Path, default=ROOT / "docs")
    p.add_argument("--no-extra", dest="extra", action="store_false",
                   help="the presets only, without EXTRA_CASES (their configurations)")
    args = p.parse_args(argv)
    if set(FIGURE_WORDS) != set(FIGURES):
        p.error(f"the figures {FIGURES} of write_datasheet need captions in FIGURE_WORDS")
    presets = [x for x in args.presets.split(",") if x]
    unknown = [x for x in presets if x not in gyroctl.PRESETS]
    if unknown:
        p.error(f"unknown presets {unknown}; available: {', '.join(gyroctl.PRESETS)}")
    # The presets, then (by default) the extra cases of those presets.
    cases = [(x, None, "") for x in presets]
    if args.extra:
        cases += [c for c in EXTRA_CASES if c[0] in presets]

    import numpy

    load_before = os.getloadavg()
    started = datetime.datetime.now(datetime.timezone.utc)
    rendered: list[tuple[Path, bytes]] = []
    sections: list[str] = []
    walls: dict[str, float] = {}
    sheets: dict = {}
    for preset, config, what in cases:
        key = _key(preset, config)
        t0 = time.perf_counter()
        sheet = datasheet(load_scenario(preset, None if config is None else ROOT / config),
                          quick=args.quick, workers=args.workers)
        walls[key] = wall = time.perf_counter() - t0
        sheets[key] = sheet
        with tempfile.TemporaryDirectory() as tmp:  # the files gyroctl datasheet writes
            write_datasheet(tmp, sheet, command=_command(preset, args.quick, config))
            for name in ("datasheet.json", *FIGURE_WORDS):
                rendered.append((args.docs / STATIC / f"{key}_{name}",
                                 (Path(tmp) / name).read_bytes()))
        sections += _section(preset, sheet, wall, config, what)
        print(f"{key}: {wall:.1f} s", file=sys.stderr)
    load_after = os.getloadavg()

    plan = "quick" if args.quick else "full"
    command = "python scripts/make_datasheet_page.py" + (" --quick" if args.quick else "")
    loads = (f"{load_before[0]:.2f}, {load_before[1]:.2f}, {load_before[2]:.2f} before; "
             f"{load_after[0]:.2f}, {load_after[1]:.2f}, {load_after[2]:.2f} after")
    lines = [
        "..  Generated by scripts/make_datasheet_page.py; do not edit by hand.",
        "",
        ".. _datasheets:",
        "",
        "Datasheets of the identify presets",
        "==================================",
        "",
        "The datasheet of each ``-identify`` preset, every registered law in a column and",
        "the least-squares baseline where a row applies, as ``gyroctl datasheet`` measures",
        "it (:ref:`cli-datasheet` gives each row's definition and measurement;",
        ":doc:`tutorials/datasheet` how to read it), and of the cases below them: a",
        "preset with a configuration file of ``examples/`` (at the datasheet's 1.5 µs",
        "controller, fei2012-identify's composite gains diverge from power-on; with a",
        "0.5 µs controller every law holds). Regenerated with::",
        "",
        f"    {command}",
        "",
    ]
    if args.quick:
        lines += [
            ".. note::",
            "",
            "   This page was made with the **quick plan** (``--quick``, for CI and the",
            "   docs): fewer rates, shorter runs, no bisection of the range, five test",
            "   frequencies, and Allan runs of a fraction of a second (their horizon is in",
            "   each preset's conditions). It shows the form of a datasheet and the order",
            "   of its numbers, not a datasheet: the full plan is",
            "   ``python scripts/make_datasheet_page.py`` (``gyroctl datasheet`` without",
            "   ``--quick``).",
            "",
        ]
    lines += [
        f"Measured on {started:%Y-%m-%d %H:%M} UTC with gyroctl {gyroctl.__version__} "
        f"(numpy {numpy.__version__}, Python {platform.python_version()}), the {plan} plan, "
        f"on {os.cpu_count()} CPU(s) ({cpu_model()}) shared with other work: load average "
        f"(1, 5, 15 min) {loads}. Wall time: "
        + ", ".join(f"{k} {v:.1f} s" for k, v in walls.items())
        + f", {sum(walls.values()):.1f} s in all.",
        "",
        "Units: a time unit is :math:`1/\\omega_0` s; rates in deg/s (the range, the",
        "scale-factor rates), deg/h (bias, bias instability), deg/√h (ARW and its floor),",
        "deg/s/√Hz (rate noise density); the efficiency is :math:`(\\text{floor}/\\text{ARW})^2`,",
        "1 for an estimator at the bound (:ref:`theory-floor`).",
        "",
    ]
    lines += sections
    rendered.append((args.docs / PAGE, ("\n".join(lines).rstrip() + "\n").encode()))
    rendered.append((args.docs / SUMMARY,
                     ("\n".join(_summary(sheets, args.quick)).rstrip() + "\n").encode()))
    write_atomically(args.docs, rendered)  # the page and its files, all or nothing
    print(args.docs / PAGE)
    return 0


if __name__ == "__main__":
    sys.exit(main())
