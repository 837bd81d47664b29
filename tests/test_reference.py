"""The reference model of eq (6): Xm' = Am Xm with the closed-form sinusoids."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
from numpy.testing import assert_allclose, assert_array_equal

from gyroctl import ParameterError, ReferenceModel
from gyroctl.reference import REFERENCE_STATE_NAMES

PAPER = ReferenceModel(x_amplitude=1.0, x_frequency=6.71, y_amplitude=1.2, y_frequency=5.11)


def test_presets_use_the_paper_reference(preset):
    assert preset.reference == PAPER


def test_Am_is_eq_6():
    w1, w2 = 6.71, 5.11
    assert_array_equal(PAPER.Am, [[0, 1, 0, 0], [-w1**2, 0, 0, 0], [0, 0, 0, 1], [0, 0, -w2**2, 0]])


def test_Am_eigenvalues_are_the_reference_frequencies():
    eig = np.sort_complex(np.linalg.eigvals(PAPER.Am))
    expected = np.sort_complex([6.71j, -6.71j, 5.11j, -5.11j])
    # eigvals of a 4x4 block-diagonal matrix with entries up to 45: error ~ eps * 45.
    assert_allclose(eig, expected, rtol=0.0, atol=1e-12)


def test_initial_state():
    # sin(0) = 0 and cos(0) = 1 exactly, so the same products: identical.
    assert_array_equal(PAPER.initial_state(), [0.0, 6.71, 0.0, 1.2 * 5.11])


@pytest.mark.parametrize("ref", [PAPER, ReferenceModel(-0.5, 0.3, 2.0, 11.0)])
@pytest.mark.parametrize("t", [0.0, 0.05, 0.7, 2.3, 10.0])
def test_state_solves_xm_dot_equals_Am_xm(ref, t):
    exact = scipy.linalg.expm(ref.Am * t) @ ref.initial_state()
    scale = np.max(np.abs(ref.initial_state()))
    # expm (scaling and squaring) and sin/cos of w t each lose about eps * ||Am t||
    # (~1e-13 at ||Am t|| ~ 1e3); 1e-10 relative to the state amplitude keeps margin.
    assert_allclose(ref.state(t), exact, rtol=0.0, atol=1e-10 * scale)


def test_state_is_vectorised():
    t = np.linspace(0.0, 3.0, 7)
    Xm = PAPER.state(t)
    assert Xm.shape == (4, 7)
    for j, tj in enumerate(t):
        # The same expressions evaluated element-wise: identical.
        assert_array_equal(Xm[:, j], PAPER.state(float(tj)))


def test_state_derivative_is_Am_state():
    # Velocity entries are the analytic derivatives of the positions, and the
    # accelerations are -w**2 times the positions, i.e. d/dt Xm = Am Xm entry by entry.
    t = np.linspace(0.0, 5.0, 11)
    Xm = PAPER.state(t)
    a1, w1, a2, w2 = 1.0, 6.71, 1.2, 5.11
    dXm = np.array([a1 * w1 * np.cos(w1 * t), -a1 * w1**2 * np.sin(w1 * t),
                    a2 * w2 * np.cos(w2 * t), -a2 * w2**2 * np.sin(w2 * t)])
    # Products of at most three rounded factors: within a few eps of the largest term (45).
    assert_allclose(PAPER.Am @ Xm, dXm, rtol=0.0, atol=1e-13)


def test_state_space_is_named_and_autonomous():
    sys = PAPER.state_space()
    assert_array_equal(sys.A, PAPER.Am)
    assert sys.ninputs == 0
    assert sys.state_labels == list(REFERENCE_STATE_NAMES) == sys.output_labels
    assert list(REFERENCE_STATE_NAMES) == ["x_m", "x_dot_m", "y_m", "y_dot_m"]


def test_persistent_excitation_of_the_paper_reference():
    ok, detail = PAPER.persistent_excitation()
    assert ok is True
    assert "6.71" in detail and "5.11" in detail


@pytest.mark.parametrize("ref", [ReferenceModel(1.0, 6.71, 1.2, 6.71),
                                 ReferenceModel(1.0, 3.0, 2.0, 3.0)])
def test_equal_frequencies_are_not_persistently_exciting(ref):
    ok, detail = ref.persistent_excitation()
    assert ok is False
    assert "equal frequencies" in detail


@pytest.mark.parametrize("ref", [ReferenceModel(0.0, 6.71, 1.2, 5.11),
                                 ReferenceModel(1.0, 6.71, 0.0, 5.11)])
def test_zero_amplitude_is_not_persistently_exciting(ref):
    ok, detail = ref.persistent_excitation()
    assert ok is False
    assert "zero amplitude" in detail


@pytest.mark.parametrize("field", ["x_frequency", "y_frequency"])
@pytest.mark.parametrize("value", [0.0, -5.11])
def test_nonpositive_frequency_rejected(field, value, raises_field):
    kwargs = dict(x_amplitude=1.0, x_frequency=6.71, y_amplitude=1.2, y_frequency=5.11)
    with raises_field(ParameterError, f"reference.{field}"):
        ReferenceModel(**{**kwargs, field: value})


@pytest.mark.parametrize("field", ["x_amplitude", "x_frequency", "y_amplitude", "y_frequency"])
@pytest.mark.parametrize("value", [math.nan, math.inf, "1.0", True])
def test_nonfinite_or_non_number_rejected(field, value, raises_field):
    kwargs = dict(x_amplitude=1.0, x_frequency=6.71, y_amplitude=1.2, y_frequency=5.11)
    with raises_field(ParameterError, f"reference.{field}"):
        ReferenceModel(**{**kwargs, field: value})
