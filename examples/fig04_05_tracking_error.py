"""Figs 4-5 of Fei & Yang (2012): tracking errors e1 and e3 of both controllers."""

from _common import run

from gyroctl.report.figures import plot_tracking_error

if __name__ == "__main__":
    run(__doc__, ("adaptive", "sliding"), plot_tracking_error, "fig04_05_tracking_error")
