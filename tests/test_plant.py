"""Plant parameters, their non-dimensionalisation and the state space of eq (5)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from gyroctl import (
    INPUT_NAMES,
    PARAMETER_NAMES,
    STATE_NAMES,
    GyroParameters,
    NondimensionalParameters,
    ParameterError,
    plant_matrices,
    plant_state_space,
)

EPS = np.finfo(float).eps

# Section 6 of paper-notes (SI): the paper's device, and the second device of section 6.
FEI2012_SI = dict(m=0.57e-8, dxx=0.429e-6, dyy=0.687e-6, dxy=0.0429e-6, kxx=80.98,
                  kyy=71.62, kxy=5.0, omega_z=5.0, w0=1000.0, q0=1e-6)
BENCHMARK_SI = dict(m=1.8e-7, dxx=1.8e-6, dyy=1.8e-6, dxy=3.6e-7, kxx=63.955, kyy=95.92,
                    kxy=12.779, omega_z=100.0, w0=1000.0, q0=1e-6)

# The scaling worked out by hand: damping / (m w0), stiffness / (m w0**2), rate / w0.
# fei2012: m w0 = 0.57e-8 * 1000 = 5.7e-6 and m w0**2 = 5.7e-3.
FEI2012_BY_HAND = dict(dxx=0.429e-6 / 5.7e-6, dyy=0.687e-6 / 5.7e-6, dxy=0.0429e-6 / 5.7e-6,
                       wx2=80.98 / 5.7e-3, wy2=71.62 / 5.7e-3, wxy=5.0 / 5.7e-3,
                       omega_z=5.0 / 1000.0)
# benchmark: m w0 = 1.8e-7 * 1000 = 1.8e-4 and m w0**2 = 0.18.
BENCHMARK_BY_HAND = dict(dxx=1.8e-6 / 1.8e-4, dyy=1.8e-6 / 1.8e-4, dxy=3.6e-7 / 1.8e-4,
                         wx2=63.955 / 0.18, wy2=95.92 / 0.18, wxy=12.779 / 0.18,
                         omega_z=100.0 / 1000.0)


@pytest.mark.parametrize("name, si", [("fei2012", FEI2012_SI), ("benchmark", BENCHMARK_SI)])
def test_presets_hold_the_paper_notes_si_values(request, name, si):
    # TOML and Python parse the same decimal literal to the same double: exact equality.
    assert request.getfixturevalue(name).plant.as_dict() == si


@pytest.mark.parametrize("si, by_hand", [(FEI2012_SI, FEI2012_BY_HAND),
                                         (BENCHMARK_SI, BENCHMARK_BY_HAND)])
def test_nondimensional_matches_the_hand_computation(si, by_hand):
    nd = GyroParameters(**si).nondimensional().as_dict()
    assert list(nd) == list(PARAMETER_NAMES)
    for key in PARAMETER_NAMES:
        # The code divides by m * w0 (rounded) where the hand form divides by the
        # literal product: a few roundings of eps/2 each, so 1e-14 is generous.
        assert_allclose(nd[key], by_hand[key], rtol=1e-14, atol=0.0, err_msg=key)


@pytest.mark.parametrize(
    "si, key, printed, atol",
    # atol is half a unit in the last printed digit of paper-notes; for values printed
    # exactly (0.005, 0.01, 0.002, 0.1) it is a few ulps of the value.
    [
        (FEI2012_SI, "wx2", 14207.0175, 5e-5),
        (FEI2012_SI, "wy2", 12564.9123, 5e-5),
        (FEI2012_SI, "wxy", 877.1930, 5e-5),
        (FEI2012_SI, "dxx", 0.075263, 5e-7),
        (FEI2012_SI, "dyy", 0.120526, 5e-7),
        (FEI2012_SI, "dxy", 0.0075263, 5e-8),
        (FEI2012_SI, "omega_z", 0.005, 1e-18),
        (BENCHMARK_SI, "wx2", 355.3056, 5e-5),
        (BENCHMARK_SI, "wy2", 532.889, 5e-4),
        (BENCHMARK_SI, "wxy", 70.994, 5e-4),
        (BENCHMARK_SI, "dxx", 0.01, 1e-17),
        (BENCHMARK_SI, "dyy", 0.01, 1e-17),
        (BENCHMARK_SI, "dxy", 0.002, 1e-17),
        (BENCHMARK_SI, "omega_z", 0.1, 1e-16),
    ],
)
def test_nondimensional_matches_the_printed_values(si, key, printed, atol):
    assert_allclose(getattr(GyroParameters(**si).nondimensional(), key), printed,
                    rtol=0.0, atol=atol)


def test_preset_fixtures_are_the_scaled_presets(fei2012_plant, benchmark_plant):
    # Same formula applied to the same doubles: exact.
    assert fei2012_plant == GyroParameters(**FEI2012_SI).nondimensional()
    assert benchmark_plant == GyroParameters(**BENCHMARK_SI).nondimensional()


@pytest.mark.parametrize("si", [FEI2012_SI, BENCHMARK_SI])
def test_to_si_inverts_nondimensional(si):
    p = GyroParameters(**si)
    back = p.nondimensional().to_si(m=p.m, w0=p.w0, q0=p.q0)
    for key, value in p.as_dict().items():
        # One division and one multiplication, each rounded: within 2 eps relative.
        assert_allclose(getattr(back, key), value, rtol=4 * EPS, atol=0.0, err_msg=key)


def test_nondimensional_inverts_to_si():
    nd = NondimensionalParameters(dxx=0.02, dyy=0.03, dxy=-0.01, wx2=2.0, wy2=3.0, wxy=-0.5,
                                  omega_z=-0.25)
    again = nd.to_si(m=2e-8, w0=5000.0, q0=2e-6).nondimensional()
    for key in PARAMETER_NAMES:
        # One multiplication and one division, each rounded: within 2 eps relative.
        assert_allclose(getattr(again, key), getattr(nd, key), rtol=4 * EPS, err_msg=key)


def test_to_si_keeps_the_scaling_constants():
    si = NondimensionalParameters(0.01, 0.01, 0.002, 355.3, 532.9, 70.99, 0.1).to_si(
        m=1.8e-7, w0=2000.0, q0=3e-6)
    assert (si.m, si.w0, si.q0) == (1.8e-7, 2000.0, 3e-6)


def test_plant_matrices_are_eq_5(fei2012_plant):
    p = fei2012_plant
    A, B = plant_matrices(p)
    # Written out from eqs (3)-(4) with X = [x, x', y, y']:
    #   x'' = ux + 2 Oz y' - dxx x' - dxy y' - wx2 x - wxy y
    #   y'' = uy - 2 Oz x' - dxy x' - dyy y' - wxy x - wy2 y
    rng = np.random.default_rng(5)
    for _ in range(5):
        X, u = rng.standard_normal(4), rng.standard_normal(2)
        x, xd, y, yd = X
        xdd = u[0] + 2 * p.omega_z * yd - p.dxx * xd - p.dxy * yd - p.wx2 * x - p.wxy * y
        ydd = u[1] - 2 * p.omega_z * xd - p.dxy * xd - p.dyy * yd - p.wxy * x - p.wy2 * y
        # Sums of terms up to wx2 * |X| ~ 3e4: round-off of order eps * 3e4 * 4 ~ 3e-11.
        assert_allclose(A @ X + B @ u, [xd, xdd, yd, ydd], rtol=0.0, atol=1e-10)
    assert_array_equal(B, [[0, 0], [1, 0], [0, 0], [0, 1]])


def test_plant_state_space_is_named_and_equals_the_matrices(benchmark_plant):
    sys = plant_state_space(benchmark_plant, name="g")
    A, B = plant_matrices(benchmark_plant)
    assert_array_equal(sys.A, A)
    assert_array_equal(sys.B, B)
    assert_array_equal(sys.C, np.eye(4))
    assert_array_equal(sys.D, np.zeros((4, 2)))
    assert sys.state_labels == list(STATE_NAMES) == sys.output_labels
    assert sys.input_labels == list(INPUT_NAMES)
    assert sys.name == "g"


def test_parameters_are_frozen_and_replace_revalidates(fei2012_plant, raises_field):
    with pytest.raises(dataclasses.FrozenInstanceError):
        fei2012_plant.wx2 = 1.0  # type: ignore[misc]
    assert fei2012_plant.replace(omega_z=0.5).omega_z == 0.5
    with raises_field(ParameterError, "plant.wx2"):
        fei2012_plant.replace(wx2=-1.0)


# ---------------------------------------------------------------- validation: GyroParameters


@pytest.mark.parametrize("field", ["m", "kxx", "kyy", "w0", "q0"])
@pytest.mark.parametrize("value", [0.0, -1.0])
def test_si_nonpositive_rejected(field, value, raises_field):
    with raises_field(ParameterError, f"plant.{field}"):
        GyroParameters(**{**FEI2012_SI, field: value})


@pytest.mark.parametrize("field", ["dxx", "dyy"])
def test_si_negative_damping_rejected(field, raises_field):
    with raises_field(ParameterError, f"plant.{field}"):
        GyroParameters(**{**FEI2012_SI, field: -1e-9})


def test_si_zero_damping_allowed():
    p = GyroParameters(**{**FEI2012_SI, "dxx": 0.0, "dyy": 0.0, "dxy": 0.0})
    assert p.nondimensional().dxx == 0.0


@pytest.mark.parametrize("field", list(FEI2012_SI))
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_si_nonfinite_rejected(field, value, raises_field):
    with raises_field(ParameterError, f"plant.{field}"):
        GyroParameters(**{**FEI2012_SI, field: value})


@pytest.mark.parametrize("value", ["80.98", True, None, [80.98]])
def test_si_non_number_rejected(value, raises_field):
    with raises_field(ParameterError, "plant.kxx"):
        GyroParameters(**{**FEI2012_SI, "kxx": value})


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_si_stiffness_not_positive_definite_rejected(sign, raises_field):
    bound = math.sqrt(FEI2012_SI["kxx"] * FEI2012_SI["kyy"])
    with raises_field(ParameterError, "plant.kxy"):
        GyroParameters(**{**FEI2012_SI, "kxy": sign * 1.001 * bound})
    # Just inside the bound the stiffness matrix is positive definite.
    GyroParameters(**{**FEI2012_SI, "kxy": sign * 0.999 * bound})


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_si_damping_not_psd_rejected(sign, raises_field):
    bound = math.sqrt(FEI2012_SI["dxx"] * FEI2012_SI["dyy"])
    with raises_field(ParameterError, "plant.dxy"):
        GyroParameters(**{**FEI2012_SI, "dxy": sign * 1.001 * bound})
    GyroParameters(**{**FEI2012_SI, "dxy": sign * 0.999 * bound})


def test_si_error_message_explains_the_bound():
    with pytest.raises(ParameterError, match=r"not positive definite"):
        GyroParameters(**{**FEI2012_SI, "kxy": 1000.0})


# ------------------------------------------------------ validation: NondimensionalParameters

ND = dict(dxx=0.01, dyy=0.01, dxy=0.002, wx2=355.3, wy2=532.9, wxy=70.99, omega_z=0.1)


@pytest.mark.parametrize("field", ["wx2", "wy2"])
@pytest.mark.parametrize("value", [0.0, -355.3])
def test_nd_nonpositive_frequency_rejected(field, value, raises_field):
    with raises_field(ParameterError, f"plant.{field}"):
        NondimensionalParameters(**{**ND, field: value})


@pytest.mark.parametrize("field", ["dxx", "dyy"])
def test_nd_negative_damping_rejected(field, raises_field):
    with raises_field(ParameterError, f"plant.{field}"):
        NondimensionalParameters(**{**ND, field: -0.001})


@pytest.mark.parametrize("field", list(ND))
def test_nd_nonfinite_rejected(field, raises_field):
    with raises_field(ParameterError, f"plant.{field}"):
        NondimensionalParameters(**{**ND, field: math.nan})


def test_nd_coupling_bounds(raises_field):
    with raises_field(ParameterError, "plant.wxy"):
        NondimensionalParameters(**{**ND, "wxy": math.sqrt(355.3 * 532.9) * 1.001})
    with raises_field(ParameterError, "plant.dxy"):
        NondimensionalParameters(**{**ND, "dxy": -0.0101})


def test_nd_values_become_floats():
    p = NondimensionalParameters(**{**ND, "wx2": 355, "omega_z": np.float32(0.5)})
    assert type(p.wx2) is float and type(p.omega_z) is float


@pytest.mark.parametrize("field, kwargs", [("plant.m", dict(m=0.0, w0=1000.0)),
                                           ("plant.w0", dict(m=1e-8, w0=-1.0)),
                                           ("plant.q0", dict(m=1e-8, w0=1000.0, q0=0.0))])
def test_to_si_validates_the_scaling(field, kwargs, raises_field):
    with raises_field(ParameterError, field):
        NondimensionalParameters(**ND).to_si(**kwargs)
