"""Figs 6-7 of Fei & Yang (2012): the estimate of omega_z against the truth."""

from _common import run

from gyroctl.report.figures import plot_omega_estimate

if __name__ == "__main__":
    run(__doc__, ("adaptive", "sliding"), plot_omega_estimate, "fig06_07_omega_z")
