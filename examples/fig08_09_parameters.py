"""Figs 8-9 of Fei & Yang (2012): the controller parameters K(t) against K*."""

from _common import run

from gyroctl.report.figures import plot_parameters

if __name__ == "__main__":
    run(__doc__, ("adaptive", "sliding"), plot_parameters, "fig08_09_parameters")
