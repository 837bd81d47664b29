"""Fig 10 of Fei & Yang (2012): convergence of the sliding surface s(t)."""

from _common import run

from gyroctl.report.figures import plot_sliding_surface

if __name__ == "__main__":
    run(__doc__, ("sliding",), plot_sliding_surface, "fig10_sliding_surface")
