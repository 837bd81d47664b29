"""Fig 11 of Fei & Yang (2012): the smooth sliding-mode control input u(t)."""

from _common import run

from gyroctl.report.figures import plot_control_input

if __name__ == "__main__":
    run(__doc__, ("sliding",), plot_control_input, "fig11_control_input")
