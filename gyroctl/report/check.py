"""The design report as text: what ``gyroctl design-check`` prints.

:func:`gyroctl.check.check_design` computes the report (a
:class:`~gyroctl.check.DesignReport`, with its JSON form); this module renders it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..controllers import get_controller
from ..controllers.checks import describe_matrix

if TYPE_CHECKING:  # pragma: no cover
    from ..check import DesignReport

__all__ = ["design_text"]


def design_text(report: DesignReport) -> str:
    """The human-readable design report printed by ``gyroctl design-check``.

    Parameters
    ----------
    report : DesignReport
        From :func:`gyroctl.check.check_design`.

    Returns
    -------
    str
        The nominal plant, ``A``, ``B``, ``Am``, ``K*^T`` and the matching residual,
        each law's design (its ``describe`` lines), then every check with its verdict
        (no final newline).

    Examples
    --------
    >>> from gyroctl import check_design, load_scenario
    >>> design_text(check_design(load_scenario("fei2012"))).splitlines()[-1]
    'all checks passed'
    """
    out = [f"gyroctl design-check: {report.scenario.name}", ""]
    nd = report.nominal.as_dict()
    out.append("plant (non-dimensional): "
               + ", ".join(f"{k} = {v:.6g}" for k, v in nd.items()))
    out += (describe_matrix("A", report.A) + describe_matrix("B", report.B)
            + describe_matrix("Am", report.Am))
    out += describe_matrix("K*^T (rows ux, uy)", report.matching.K_star)
    out.append(f"matching residual ||A + B K*^T - Am|| = {report.matching.residual:.3e}")
    for name, (lines, _) in report.descriptions.items():
        out += ["", f"{name}: {get_controller(name).description}"]
        out += lines
    out += ["", "checks"]
    width = max(len(c.name) for c in report.checks)
    for c in report.checks:
        out.append(f"  {'PASS' if c.passed else 'FAIL'}  {c.name:<{width}}  {c.detail}")
    n_fail = len(report.failed())
    out += ["", "all checks passed" if n_fail == 0 else f"{n_fail} check(s) FAILED"]
    return "\n".join(out)
