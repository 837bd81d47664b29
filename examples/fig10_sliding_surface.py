"""Fig 10 of Fei & Yang (2012): convergence of the sliding surface s(t)."""

from _common import run

from gyroctl.report.figures import plot_law_figure

if __name__ == "__main__":
    # The sliding law's own figure (its ``figures``, in gyroctl.controllers.sliding).
    run(__doc__, ("sliding",), lambda result: plot_law_figure(result, "sliding_surface"),
        "fig10_sliding_surface")
