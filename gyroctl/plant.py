"""The z-axis vibratory gyroscope: physical parameters, scaling and state space.

Equations (1)-(5) of Fei & Yang (2012). The dimensional model is

.. math::

    m\\ddot x + d_{xx}\\dot x + d_{xy}\\dot y + k_{xx}x + k_{xy}y = u_x + 2m\\Omega_z\\dot y \\\\
    m\\ddot y + d_{xy}\\dot x + d_{yy}\\dot y + k_{xy}x + k_{yy}y = u_y - 2m\\Omega_z\\dot x

and it is scaled by a reference mass ``m``, length ``q0`` and frequency ``w0``
(time ``tau = w0 t``, positions ``/ q0``, forces ``/ (m w0**2 q0)``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from . import _checks
from .errors import ParameterError
from .schema import Range, key

if TYPE_CHECKING:  # python-control is imported where it is used (1.9 s, scipy.signal)
    import control

__all__ = [
    "GyroParameters",
    "NondimensionalParameters",
    "plant_matrices",
    "plant_state_space",
    "STATE_NAMES",
    "INPUT_NAMES",
    "PARAMETER_NAMES",
]

#: Names of the plant states, in order: ``X = [x, x', y, y']``.
STATE_NAMES = ("x", "x_dot", "y", "y_dot")
#: Names of the control inputs, in order.
INPUT_NAMES = ("ux", "uy")
#: Names of the identified non-dimensional parameters, in the order used everywhere.
PARAMETER_NAMES = ("dxx", "dyy", "dxy", "wx2", "wy2", "wxy", "omega_z")


# The SI key a scaled parameter comes from (errors name what the user wrote).
_SI_KEY = {"dxx": "dxx", "dyy": "dyy", "dxy": "dxy", "wx2": "kxx", "wy2": "kyy",
           "wxy": "kxy", "omega_z": "omega_z"}
_SCALING = {"dxx": "dxx / (m w0)", "dyy": "dyy / (m w0)", "dxy": "dxy / (m w0)",
            "kxx": "kxx / (m w0^2)", "kyy": "kyy / (m w0^2)", "kxy": "kxy / (m w0^2)",
            "omega_z": "omega_z / w0", "w0": "m w0^2"}


def _check_damping_stiffness(prefix: str, dxx, dyy, dxy, kxx, kyy, kxy, kname) -> None:
    """Stiffness must be positive definite, damping positive semidefinite."""
    if kxy * kxy >= kxx * kyy:
        raise ParameterError(
            f"{prefix}{kname[2]}",
            f"|{kname[2]}| = {abs(kxy):.6g} makes the stiffness matrix "
            f"[[{kname[0]}, {kname[2]}], [{kname[2]}, {kname[1]}]] not positive definite "
            f"(need {kname[2]}**2 < {kname[0]} * {kname[1]} = {kxx * kyy:.6g})",
        )
    if dxy * dxy > dxx * dyy:
        raise ParameterError(
            f"{prefix}dxy",
            f"|dxy| = {abs(dxy):.6g} makes the damping matrix [[dxx, dxy], [dxy, dyy]] "
            f"not positive semidefinite (need dxy**2 <= dxx * dyy = {dxx * dyy:.6g})",
        )


def _replace(self, **changes: float):
    """A copy with some fields changed (validated again).

    Parameters
    ----------
    **changes : float
        New values of fields, by name.

    Returns
    -------
    same type as the parameters
        The copy.
    """
    return dataclasses.replace(self, **changes)


@dataclass(frozen=True)
class NondimensionalParameters:
    """Non-dimensional gyroscope parameters of eqs (3)-(4).

    All values are non-dimensional: damping is divided by ``m w0``, stiffness by
    ``m w0**2`` and the angular rate by ``w0``.

    Parameters
    ----------
    dxx, dyy : float
        Damping of the x and y axes, ``>= 0``.
    dxy : float
        Cross damping; ``dxy**2 <= dxx * dyy``.
    wx2, wy2 : float
        Squared natural frequencies of the x and y axes, ``> 0``.
    wxy : float
        Cross stiffness (quadrature coupling); ``wxy**2 < wx2 * wy2``.
    omega_z : float
        Angular rate about z.

    Raises
    ------
    ParameterError
        If a value is not finite or out of range; the message names the field.

    Examples
    --------
    >>> p = NondimensionalParameters(dxx=0.01, dyy=0.01, dxy=0.002,
    ...                              wx2=355.3, wy2=532.9, wxy=70.99, omega_z=0.1)
    >>> p.omega_z
    0.1
    """

    dxx: float
    dyy: float
    dxy: float
    wx2: float
    wy2: float
    wxy: float
    omega_z: float

    def __post_init__(self) -> None:
        pre = "plant."
        _checks.coerce(self, pre, {**dict.fromkeys(("dxx", "dyy"), _checks.nonnegative),
                                   **dict.fromkeys(("wx2", "wy2"), _checks.positive),
                                   **dict.fromkeys(("dxy", "wxy", "omega_z"), _checks.finite)})
        _check_damping_stiffness(
            pre, self.dxx, self.dyy, self.dxy, self.wx2, self.wy2, self.wxy, ("wx2", "wy2", "wxy")
        )

    def as_dict(self) -> dict[str, float]:
        """The parameters as a plain dict keyed by :data:`PARAMETER_NAMES`."""
        return {name: getattr(self, name) for name in PARAMETER_NAMES}

    def to_si(self, m: float, w0: float, q0: float = 1e-6) -> GyroParameters:
        """Undo the scaling: physical parameters for mass ``m`` [kg] and ``w0`` [rad/s].

        Parameters
        ----------
        m : float
            Proof mass [kg], ``> 0``.
        w0 : float
            Reference frequency of the scaling [rad/s], ``> 0``.
        q0 : float, optional
            Reference length of the scaling [m], ``> 0``.

        Returns
        -------
        GyroParameters
            The physical parameters.

        Examples
        --------
        >>> p = NondimensionalParameters(0.01, 0.01, 0.002, 355.3, 532.9, 70.99, 0.1)
        >>> round(p.to_si(m=1.8e-7, w0=1000.0).omega_z, 12)
        100.0
        """
        m = _checks.positive("plant.m", m)
        w0 = _checks.positive("plant.w0", w0)
        return GyroParameters(
            m=m,
            dxx=self.dxx * m * w0,
            dyy=self.dyy * m * w0,
            dxy=self.dxy * m * w0,
            kxx=self.wx2 * m * w0**2,
            kyy=self.wy2 * m * w0**2,
            kxy=self.wxy * m * w0**2,
            omega_z=self.omega_z * w0,
            w0=w0,
            q0=q0,
        )

    replace = _replace


@dataclass(frozen=True)
class GyroParameters:
    """Physical (SI) gyroscope parameters of eqs (1)-(2) and the scaling constants.

    Parameters
    ----------
    m : float
        Proof mass [kg], ``> 0``.
    dxx, dyy : float
        Damping coefficients [N s/m], ``>= 0``.
    dxy : float
        Cross damping [N s/m]; ``dxy**2 <= dxx * dyy`` (the damping matrix is
        positive semidefinite).
    kxx, kyy : float
        Spring constants [N/m], ``> 0``.
    kxy : float
        Cross stiffness [N/m]; ``kxy**2 < kxx * kyy`` (the stiffness matrix is
        positive definite).
    omega_z : float
        Angular rate about z [rad/s], finite, either sign.
    w0 : float
        Reference frequency of the scaling [rad/s], ``> 0``.
    q0 : float
        Reference length of the scaling [m], ``> 0``. It scales positions and
        forces only; the non-dimensional model does not depend on it.

    Raises
    ------
    ParameterError
        If a value is not finite or out of range; the message names the field.

    Examples
    --------
    >>> p = GyroParameters(m=1.8e-7, dxx=1.8e-6, dyy=1.8e-6, dxy=3.6e-7,
    ...                    kxx=63.955, kyy=95.92, kxy=12.779, omega_z=100.0)
    >>> nd = p.nondimensional()
    >>> round(nd.wx2, 2), round(nd.dxx, 6), round(nd.omega_z, 6)
    (355.31, 0.01, 0.1)
    """

    # Each key of [plant], declared once: unit and admissible range, with the reason
    # (gyroctl.schema.key); the loader, the configuration reference and ``presets
    # show`` read them from here.
    m: float = key(unit="kg", range=Range(1e-15, 1e3, "a proof mass in kg; beyond, the "
                                          "scaled stiffness k / (m w0^2) leaves float64's "
                                          "useful range"))
    dxx: float = key(unit="N s/m", range=Range(0.0, 1e6, "damping in N s/m; also the scaled "
                                               "dxx / (m w0) <= 1e4"))
    dyy: float = key(unit="N s/m", range=Range(0.0, 1e6, "damping in N s/m; also the scaled "
                                               "dyy / (m w0) <= 1e4"))
    dxy: float = key(unit="N s/m", range=Range(-1e6, 1e6, "cross damping in N s/m (|dxy| <= "
                                               "sqrt(dxx dyy)); also the scaled |dxy| / "
                                               "(m w0) <= 1e4"))
    kxx: float = key(unit="N/m", range=Range(0.0, 1e12, "spring constant in N/m; also the "
                                             "scaled kxx / (m w0^2) <= 1e8", low_open=True))
    kyy: float = key(unit="N/m", range=Range(0.0, 1e12, "spring constant in N/m; also the "
                                             "scaled kyy / (m w0^2) <= 1e8", low_open=True))
    kxy: float = key(unit="N/m", range=Range(-1e12, 1e12, "cross stiffness in N/m (|kxy| < "
                                             "sqrt(kxx kyy)); also the scaled |kxy| / "
                                             "(m w0^2) <= 1e8"))
    omega_z: float = key(unit="rad/s", range=Range(-1e9, 1e9, "an angular rate in rad/s; also "
                                                   "|omega_z| / w0 <= 1e8"))
    w0: float = key(1000.0, unit="rad/s", range=Range(1e-3, 1e9, "the scaling frequency in "
                                                      "rad/s; w0^2 must not underflow or "
                                                      "overflow"))
    q0: float = key(1e-6, unit="m", range=Range(1e-15, 1e3, "the scaling length in m"))

    def __post_init__(self) -> None:
        pre = "plant."
        _checks.coerce(self, pre, {
            **dict.fromkeys(("m", "kxx", "kyy", "w0", "q0"), _checks.positive),
            **dict.fromkeys(("dxx", "dyy"), _checks.nonnegative),
            **dict.fromkeys(("dxy", "kxy", "omega_z"), _checks.finite)})
        _check_damping_stiffness(
            pre, self.dxx, self.dyy, self.dxy, self.kxx, self.kyy, self.kxy, ("kxx", "kyy", "kxy")
        )

    def nondimensional(self) -> NondimensionalParameters:
        """The scaled parameters of eqs (3)-(4)."""
        try:
            return self._scaled()
        except (ArithmeticError, ParameterError) as exc:
            derived = getattr(exc, "field", "").removeprefix("plant.")
            key = _SI_KEY.get(derived, "w0")
            raise ParameterError(
                f"plant.{key}", f"with m = {self.m:g} and w0 = {self.w0:g} the scaled model "
                f"of eqs (3)-(4) is not usable ({_SCALING[key]}): {exc}; choose w0 nearer "
                "sqrt(kxx / m)") from None

    def _scaled(self) -> NondimensionalParameters:
        m, w0 = self.m, self.w0
        return NondimensionalParameters(
            dxx=self.dxx / (m * w0),
            dyy=self.dyy / (m * w0),
            dxy=self.dxy / (m * w0),
            wx2=self.kxx / (m * w0**2),
            wy2=self.kyy / (m * w0**2),
            wxy=self.kxy / (m * w0**2),
            omega_z=self.omega_z / w0,
        )

    @property
    def force_scale(self) -> float:
        """Newtons per unit of non-dimensional force: ``m w0**2 q0`` [N].

        A control or disturbance force ``u`` of eqs (3)-(4) is ``u * force_scale`` N.

        Examples
        --------
        >>> p = GyroParameters(m=1.8e-7, dxx=1.8e-6, dyy=1.8e-6, dxy=3.6e-7,
        ...                    kxx=63.955, kyy=95.92, kxy=12.779, omega_z=100.0)
        >>> p.force_scale  # 1.8e-7 kg (1000 rad/s)^2 1e-6 m
        1.8e-07
        """
        return self.m * self.w0**2 * self.q0

    def as_dict(self) -> dict[str, float]:
        """All fields as a plain dict."""
        return dataclasses.asdict(self)

    replace = _replace


def plant_matrices(params: NondimensionalParameters) -> tuple[np.ndarray, np.ndarray]:
    """The matrices ``A`` (4x4) and ``B`` (4x2) of eq (5), ``X' = A X + B u``.

    Parameters
    ----------
    params : NondimensionalParameters
        The plant.

    Returns
    -------
    A : ndarray, shape (4, 4)
        State matrix, states ``[x, x', y, y']``.
    B : ndarray, shape (4, 2)
        Input matrix, inputs ``[ux, uy]``.

    Examples
    --------
    >>> p = NondimensionalParameters(0.01, 0.01, 0.002, 355.3, 532.9, 70.99, 0.1)
    >>> A, B = plant_matrices(p)
    >>> A[1]
    array([-3.553e+02, -1.000e-02, -7.099e+01,  1.980e-01])
    """
    _checks.instance("params", params, NondimensionalParameters)
    p = params
    A = np.array(
        [
            [0.0, 1.0, 0.0, 0.0],
            [-p.wx2, -p.dxx, -p.wxy, -(p.dxy - 2.0 * p.omega_z)],
            [0.0, 0.0, 0.0, 1.0],
            [-p.wxy, -(p.dxy + 2.0 * p.omega_z), -p.wy2, -p.dyy],
        ]
    )
    B = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 0.0], [0.0, 1.0]])
    return A, B


def plant_state_space(params: NondimensionalParameters, name: str = "gyro") -> control.StateSpace:
    """The plant as a python-control ``StateSpace`` with named states and inputs.

    The outputs are the full state ``X``.

    Parameters
    ----------
    params : NondimensionalParameters
        The plant.
    name : str, optional
        Name of the system (for ``control.interconnect``).

    Returns
    -------
    control.StateSpace
        States and outputs named :data:`STATE_NAMES`, inputs :data:`INPUT_NAMES`.

    Examples
    --------
    >>> p = NondimensionalParameters(0.01, 0.01, 0.002, 355.3, 532.9, 70.99, 0.1)
    >>> sys = plant_state_space(p)
    >>> sys.state_labels, sys.input_labels
    (['x', 'x_dot', 'y', 'y_dot'], ['ux', 'uy'])
    """
    import control  # deferred: python-control loads scipy.signal (1.9 s)

    A, B = plant_matrices(params)
    return control.ss(
        A,
        B,
        np.eye(4),
        np.zeros((4, 2)),
        states=list(STATE_NAMES),
        inputs=list(INPUT_NAMES),
        outputs=list(STATE_NAMES),
        name=name,
    )
