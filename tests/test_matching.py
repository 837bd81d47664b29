"""The matching condition A + B K*^T = Am and the map between K and the plant."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from gyroctl import (
    PARAMETER_NAMES,
    DesignError,
    MatchingError,
    NondimensionalParameters,
    ParameterError,
    ReferenceModel,
    estimates_from_gain,
    ideal_gain,
    matching_gain,
    parameters_from_gain,
    plant_matrices,
)

EPS = np.finfo(float).eps
PAPER_REF = ReferenceModel(1.0, 6.71, 1.2, 5.11)

# Hand-picked plants beyond the presets: signs of the couplings and of the rate flipped.
OTHER_PLANTS = [
    NondimensionalParameters(dxx=0.3, dyy=0.2, dxy=-0.1, wx2=2.0, wy2=5.0, wxy=-1.5,
                             omega_z=-0.7),
    NondimensionalParameters(dxx=0.0, dyy=0.0, dxy=0.0, wx2=40.0, wy2=41.0, wxy=0.0,
                             omega_z=3.0),
]


@pytest.fixture(params=["fei2012", "benchmark", "other0", "other1"])
def plant_and_ref(request):
    if request.param.startswith("other"):
        return OTHER_PLANTS[int(request.param[-1])], ReferenceModel(0.5, 1.3, 2.0, 0.4)
    scenario = request.getfixturevalue(request.param)
    return scenario.plant.nondimensional(), scenario.reference


def test_matching_gain_reproduces_Am(plant_and_ref):
    p, ref = plant_and_ref
    A, B = plant_matrices(p)
    res = matching_gain(A, B, ref.Am)
    assert res.K_star.shape == (2, 4)
    # Rows 2 and 4 are Am - A to within the subtraction's rounding, eps * max|A|.
    assert_allclose(A + B @ res.K_star, ref.Am, rtol=0.0, atol=4 * EPS * np.abs(A).max())
    # The reported residual is this very norm.
    assert res.residual == np.linalg.norm(A + B @ res.K_star - ref.Am)


def test_matching_gain_equals_the_closed_form(plant_and_ref):
    p, ref = plant_and_ref
    A, B = plant_matrices(p)
    K_closed = ideal_gain(p, ref)
    # lstsq with B's orthonormal columns picks rows of Am - A: both forms differ only
    # by the rounding of entries as large as max|A| (and of the 2 Oz terms).
    assert_allclose(matching_gain(A, B, ref.Am).K_star, K_closed, rtol=0.0,
                    atol=8 * EPS * np.abs(A).max())
    # And the closed form satisfies the matching condition by itself.
    assert_allclose(A + B @ K_closed, ref.Am, rtol=0.0, atol=4 * EPS * np.abs(A).max())


def test_ideal_gain_is_the_paper_notes_formula(benchmark_plant):
    p, w1, w2 = benchmark_plant, 6.71, 5.11
    K = ideal_gain(p, PAPER_REF)
    expected = [[p.wx2 - w1**2, p.dxx, p.wxy, p.dxy - 2 * p.omega_z],
                [p.wxy, p.dxy + 2 * p.omega_z, p.wy2 - w2**2, p.dyy]]
    # Same arithmetic in the same order: identical.
    assert_array_equal(K, expected)


def test_matching_fails_when_unreachable_rows_differ(fei2012_plant):
    A, B = plant_matrices(fei2012_plant)
    Am = PAPER_REF.Am.copy()
    Am[0, 1] = 2.0  # row 1 (x' = x_dot) is not reached by B
    with pytest.raises(MatchingError, match=r"rows \[0, 2\]"):
        matching_gain(A, B, Am)
    assert issubclass(MatchingError, DesignError)


def test_parameters_round_trip_through_the_gain(plant_and_ref):
    p, ref = plant_and_ref
    q = parameters_from_gain(ideal_gain(p, ref), ref)
    for name in PARAMETER_NAMES:
        # Each parameter is recovered by a sum or difference of K entries; the 2 Oz
        # terms can be 100x dxy (benchmark: 0.2 vs 0.002), so cancellation costs up to
        # ~100 eps relative, and wx2 = (wx2 - w1**2) + w1**2 a few eps absolute.
        assert_allclose(getattr(q, name), getattr(p, name), rtol=1e-12, atol=4 * EPS * p.wx2,
                        err_msg=name)


def test_estimates_from_a_stacked_gain(fei2012_plant, benchmark_plant):
    plants = [fei2012_plant, benchmark_plant, *OTHER_PLANTS,
              fei2012_plant.replace(omega_z=0.05, dxy=-0.001)]
    stack = np.stack([ideal_gain(p, PAPER_REF) for p in plants])
    assert stack.shape == (5, 2, 4)
    est = estimates_from_gain(stack, PAPER_REF)
    assert set(est) == set(PARAMETER_NAMES) | {"wxy_mismatch"}
    for name in PARAMETER_NAMES:
        assert est[name].shape == (5,)
        expected = [getattr(p, name) for p in plants]
        # Same round-off budget as the single-gain round trip above.
        assert_allclose(est[name], expected, rtol=1e-12, atol=4 * EPS * 14207.1, err_msg=name)
    # wxy sits in K^T[0, 2] and K^T[1, 0], copied from the same float: exactly equal.
    assert_array_equal(est["wxy_mismatch"], np.zeros(5))
    # Each slice of the stack gives what a single (2, 4) gain gives.
    single = estimates_from_gain(stack[3], PAPER_REF)
    for name, value in single.items():
        assert np.ndim(value) == 0
        assert value == est[name][3]


def test_estimates_report_wxy_mismatch(benchmark_plant):
    K = ideal_gain(benchmark_plant, PAPER_REF)
    K[0, 2] += 0.5
    est = estimates_from_gain(K, PAPER_REF)
    # One addition and one halving of 70.99 + 0.5: a few eps * 71.
    assert_allclose(est["wxy_mismatch"], 0.5, rtol=0.0, atol=1e-13)
    assert_allclose(est["wxy"], benchmark_plant.wxy + 0.25, rtol=0.0, atol=1e-13)


def test_estimates_do_not_validate_but_parameters_do(benchmark_plant, raises_field):
    K = 0.95 * ideal_gain(benchmark_plant, PAPER_REF)
    K[0, 1] = -0.5  # a transient estimate with negative x damping
    assert estimates_from_gain(K, PAPER_REF)["dxx"] == -0.5
    with raises_field(ParameterError, "plant.dxx"):
        parameters_from_gain(K, PAPER_REF)


def test_omega_z_reads_back_from_the_k_entries(fei2012_plant):
    # Section 3 of paper-notes: Oz = (K^T[1,1] - K^T[0,3]) / 4, dxy = (K^T[1,1] + K^T[0,3]) / 2.
    K = ideal_gain(fei2012_plant, PAPER_REF)
    est = estimates_from_gain(K, PAPER_REF)
    assert est["omega_z"] == (K[1, 1] - K[0, 3]) / 4
    assert est["dxy"] == (K[1, 1] + K[0, 3]) / 2
    # Recovering 0.005 from entries of size 0.0175: round-off ~ eps * 0.0175.
    assert_allclose(est["omega_z"], 0.005, rtol=1e-13)


def test_hot_path_estimates_agree_with_the_library_map():
    # Two forms of one map (adaptive.estimate_vector in the simulation's hot path,
    # matching.estimates_from_gain for arrays): identical arithmetic, so equal to round-off.
    from gyroctl.controllers.gainlaw import estimate_vector
    from gyroctl.plant import PARAMETER_NAMES
    from gyroctl.reference import ReferenceModel

    ref = ReferenceModel(1.0, 6.71, 1.2, 5.11)
    rng = np.random.default_rng(7)
    for _ in range(20):
        KT = rng.normal(scale=[[1e4, 0.1, 900, 0.01], [900, 0.1, 1e4, 0.1]])
        lib = estimates_from_gain(KT, ref)
        hot = estimate_vector(KT, ref.x_frequency**2, ref.y_frequency**2)
        np.testing.assert_allclose(hot, [lib[k] for k in PARAMETER_NAMES], rtol=1e-15,
                                   atol=0.0)
