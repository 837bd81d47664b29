"""Tests of :mod:`gyroctl.blocks`: each subsystem's Jacobians, the fused closed loop
against the ``control.interconnect`` model of record, and ``[simulation] engine``.

The blocks are taken from built closed loops (``ClosedLoop.blocks``), so they are the
ones a simulation runs. Random draws are seeded.
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from gyroctl import ParameterError, load_scenario, scenario_from_dict, scenario_to_toml
from gyroctl.blocks import Block, NumericalJacobianWarning, fuse
from gyroctl.config import tomllib
from gyroctl.plant import plant_matrices
from gyroctl.simulation import build_closed_loop, run_closed_loop

PRESET_NAMES = ("fei2012", "benchmark")
CONTROLLERS = ("adaptive", "sliding")
EPS = float(np.finfo(float).eps)

# Round-off of one evaluation of f_i: at most ROUND_OFF_OPS * eps * S_i, with S_i the
# magnitude of the terms summed into f_i (sums of at most 16 products here: a dot
# product of length n errs by at most n eps sum|terms|). These are worst-case bounds:
# the measured errors are 1-2 % of the bound where only round-off counts and up to
# 17 % of it at ||s|| = 1e-8 (truncation); a Jacobian 1 % off there fails.
ROUND_OFF_OPS = 16


# --------------------------------------------------------------------- helpers

def _loop(preset: str, controller: str, overrides: dict | None = None, t_final: float = 1.0):
    scenario = load_scenario(preset)
    if overrides:
        scenario = scenario.with_overrides(overrides)
    return build_closed_loop(scenario, controller, t_final)


def central_difference(f, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Central-difference Jacobian of ``f`` at ``v`` and the steps, ``h_j = 1e-6 max(1, |v_j|)``.

    The quotient divides by the step as represented (``(v_j + h) - (v_j - h)``), so
    the rounding of ``v_j +- h`` adds no error of its own.
    """
    h = 1e-6 * np.maximum(1.0, np.abs(v))
    cols = []
    for j in range(v.size):
        vp, vm = v.copy(), v.copy()
        vp[j] += h[j]
        vm[j] -= h[j]
        cols.append((f(vp) - f(vm)) / (vp[j] - vm[j]))
    return np.column_stack(cols), h


def fd_tolerance(J: np.ndarray, f0: np.ndarray, v: np.ndarray, h: np.ndarray,
                 truncation: np.ndarray | float = 0.0) -> np.ndarray:
    """Bound on ``|central difference - J|``, entry by entry: round-off + truncation.

    Round-off: each of the two evaluations of ``f_i`` errs by at most
    ``ROUND_OFF_OPS * eps * S_i``; their difference over ``2 h_j`` errs by at most
    ``ROUND_OFF_OPS * eps * S_i / h_j``. ``S_i = (|J| |v|)_i + |f_i - (J v)_i|`` is the
    size of the terms of ``f_i``: the linear ones and the rest (time-dependent
    reference and disturbance terms, the quadratic part). Truncation: zero where
    ``f`` is a polynomial of degree <= 2 along each coordinate (the central difference
    is then exact), otherwise the ``truncation`` array (see
    :func:`switching_truncation`). A factor 2 on the whole bound covers the crude
    estimate of ``S``.
    """
    S = np.abs(J) @ np.abs(v) + np.abs(f0 - J @ v)
    return 2.0 * (ROUND_OFF_OPS * EPS * S[:, None] / h[None, :] + truncation)


def switching_truncation(P: np.ndarray, C: np.ndarray, s: np.ndarray, epsilon: float,
                         h: np.ndarray) -> np.ndarray:
    """Truncation bound of the central difference of ``P phi(s0 + C v)`` (``phi`` =
    ``switching_direction``), entry ``(i, j)``.

    ``phi'`` is Lipschitz (``phi`` is not C^2 at ``s = 0``, which a step can straddle
    near ``s = 0``): ``|(g(h) - g(-h)) / 2h - g'(0)| <= (1/2h) int_{-h}^{h} |g'(t) - g'(0)|
    dt <= L h / 2``, ``L = sup |g''|``. For ``phi(s) = s / (||s|| + eps)``,
    ``||phi''[c, c]|| <= 6 ||c||^2 / (||s|| + eps)^2``, with ``||s||`` its smallest
    value on the segment, ``max(0, ||s0|| - ||c_j|| h_j)``.
    """
    c_norm = np.linalg.norm(C, axis=0)
    r_min = np.maximum(0.0, np.linalg.norm(s) - c_norm * h)
    L = 6.0 * c_norm**2 / (r_min + epsilon) ** 2
    return np.linalg.norm(P, axis=1)[:, None] * (0.5 * L * h)[None, :]


def assert_jacobian(f, J: np.ndarray, v: np.ndarray, truncation=None) -> float:
    """``J`` matches the central difference of ``f`` at ``v``; returns max error / bound."""
    fd, h = central_difference(f, v)
    tol = fd_tolerance(J, f(v), v, h, 0.0 if truncation is None else truncation(h))
    err = np.abs(fd - J)
    worst = np.unravel_index(np.argmax(err / tol), err.shape)
    assert np.all(err <= tol), (f"entry {worst}: |fd - J| = {err[worst]:.3g} > bound "
                                f"{tol[worst]:.3g} (J = {J[worst]:.6g}, fd = {fd[worst]:.6g})")
    return float(np.max(err / tol))


def random_block_point(rng, loop, s_norm: float | None = None):
    """``(t, x, u)`` of the controller block: ``K`` within 10 % of ``x0``, ``X, Xm`` of
    order 1, ``z`` small or, for the sliding block with ``s_norm``, such that
    ``||s|| = s_norm``."""
    K = loop.x0[8:16] * (1.0 + 0.1 * rng.standard_normal(8))
    X, Xm = rng.standard_normal(4), rng.standard_normal(4)
    t = float(rng.uniform(0.0, 1.0))
    if loop.controller == "adaptive":
        return t, K, np.concatenate([X, Xm])
    lam = loop.design.lambda_
    if s_norm is None:
        z = 1e-3 * rng.standard_normal(2)
    else:
        d = rng.standard_normal(2)
        z = lam @ (X - Xm) - s_norm * d / np.linalg.norm(d)
    return t, np.concatenate([K, z]), np.concatenate([X, Xm])


def random_state(rng, loop, s_norm: float | None = None, t: float | None = None):
    """``(t, q)`` of the closed loop, as :func:`random_block_point`."""
    t0, x, u = random_block_point(rng, loop, s_norm)
    t = t0 if t is None else t
    X, Xm = u[0:4], u[4:8]  # the closed loop integrates the reference: Xm is a state
    if loop.controller == "sliding" and s_norm is not None:
        d = rng.standard_normal(2)
        x[8:10] = loop.design.lambda_ @ (X - Xm) - s_norm * d / np.linalg.norm(d)
    return t, np.concatenate([X, Xm, x])


# ------------------------------------------------------------- block Jacobians

S_NORMS = (None, 1e-8, 1.0)  # z small (||s|| ~ 10), just off s = 0, far outside eps


@pytest.mark.parametrize("preset", PRESET_NAMES)
def test_plant_update_jacobian(preset):
    loop = _loop(preset, "adaptive")
    plant = loop.blocks[0]
    assert plant.output is None and plant.output_jacobian is None  # y = x
    rng = np.random.default_rng(1)
    for _ in range(4):
        t, x, u = float(rng.uniform()), rng.standard_normal(4), rng.standard_normal(8)
        fx, fu = plant.update_jacobian(t, x, u, {})
        v = np.concatenate([x, u])
        assert_jacobian(lambda w, t=t: plant.update(t, w[:4], w[4:], {}),
                        np.hstack([fx, fu]), v)


@pytest.mark.parametrize("preset", PRESET_NAMES)
@pytest.mark.parametrize("controller", CONTROLLERS)
def test_controller_block_jacobians(preset, controller):
    loop = _loop(preset, controller)
    block = loop.blocks[3]
    nx = len(block.states)
    rng = np.random.default_rng(2)
    cases = S_NORMS if controller == "sliding" else (None,)
    for s_norm in cases:
        for _ in range(3):
            t, x, u = random_block_point(rng, loop, s_norm)
            v = np.concatenate([x, u])

            def split(f, t=t):
                return lambda w: f(t, w[:nx], w[nx:], {})

            fx, fu = block.update_jacobian(t, x, u, {})
            # The gain laws are quadratic in (K, z, X, Xm): no truncation error.
            assert_jacobian(split(block.update), np.hstack([fx, fu]), v)
            gx, gu = block.output_jacobian(t, x, u, {})
            trunc = None
            if controller == "sliding":
                d = loop.design
                lam = d.lambda_
                s = lam @ (u[0:4] - u[4:8]) - x[8:10]
                if s_norm is not None:
                    assert np.isclose(np.linalg.norm(s), s_norm, rtol=1e-6, atol=1e-12)
                P = np.zeros((len(block.outputs), 2))
                P[0:2] = -d.switching_matrix()  # u = ... - (lam B)^-1 rho phi(s)
                C = np.hstack([np.zeros((2, 8)), -np.eye(2), lam, -lam])  # ds/dv

                def trunc(h, P=P, C=C, s=s, eps=d.epsilon):
                    return switching_truncation(P, C, s, eps, h)
            assert_jacobian(split(block.output), np.hstack([gx, gu]), v, trunc)


# -------------------------------------------------------- fused closed loop

def _fused_truncation(loop, q, t):
    """Truncation bound of the closed loop's central difference (sliding: the plant
    rows through ``B u``, the only non-quadratic term)."""
    if loop.controller == "adaptive":
        return None
    d = loop.design
    lam = d.lambda_
    s = lam @ (q[0:4] - q[4:8]) - q[16:18]
    _, B = plant_matrices(loop.truth)
    P = np.zeros((loop.fused.nstates, 2))
    P[0:4] = -B @ d.switching_matrix()
    C = np.hstack([lam, -lam, np.zeros((2, 8)), -np.eye(2)])  # ds/dq, q = [X, Xm, K, z]
    return lambda h: switching_truncation(P, C, s, d.epsilon, h)


@pytest.mark.parametrize("preset", PRESET_NAMES)
@pytest.mark.parametrize("controller", CONTROLLERS)
@pytest.mark.parametrize("disturbed", [True, False], ids=["disturbed", "undisturbed"])
def test_fused_jacobian_matches_central_differences(preset, controller, disturbed):
    overrides = None if disturbed else {"disturbance": {"matched_std": 0.0}}
    loop = _loop(preset, controller, overrides)
    assert loop.scenario.uncertainty.enabled
    assert (loop.held is not None) is disturbed
    params = {"hold_index": 3} if disturbed else None
    fused = loop.fused
    rng = np.random.default_rng(3)
    cases = S_NORMS if controller == "sliding" else (None,)
    for s_norm in cases:
        for _ in range(3):
            t, q = random_state(rng, loop, s_norm)
            if s_norm is not None:  # the state is where it is meant to be
                y = dict(zip(fused.output_names, fused.outputs(t, q, params), strict=True))
                assert np.isclose(np.hypot(y["s1"], y["s2"]), s_norm, rtol=1e-6, atol=1e-12)
                assert loop.design.epsilon == 0.01
            J = fused.jacobian(t, q, params)
            assert_jacobian(lambda w, t=t: fused.rhs(t, w, params), J, q,
                            _fused_truncation(loop, q, t))


# ------------------------------------------- fused against the interconnection

@pytest.mark.parametrize("preset", PRESET_NAMES)
@pytest.mark.parametrize("controller", CONTROLLERS)
def test_fused_equals_interconnect(preset, controller):
    # The same block functions, evaluated in another order: equal to round-off.
    loop = _loop(preset, controller)
    rng = np.random.default_rng(4)
    for k in (None, 0, 5):
        params = {"hold_index": k}
        for _ in range(3):
            t, q = random_state(rng, loop)
            # The same functions on the same numbers: bit for bit.
            np.testing.assert_array_equal(loop.fused.rhs(t, q, params),
                                          loop.system.dynamics(t, q, [], params))
            np.testing.assert_array_equal(loop.fused.outputs(t, q, params),
                                          loop.system.output(t, q, [], params))
    # The disturbance reaches the right-hand side (the comparison is not vacuous).
    t, q = random_state(rng, loop)
    assert not np.allclose(loop.fused.rhs(t, q, {"hold_index": 0}),
                           loop.fused.rhs(t, q, {"hold_index": 5}))
    # Same states in the same order (python-control joins block and state with "_").
    assert list(loop.fused.state_names) == loop.system.state_labels
    # The interconnection's outputs are the outlist, in this order (it leaves them
    # unnamed, y[i]).
    assert loop.fused.output_names == loop.output_names
    assert loop.system.noutputs == len(loop.output_names)


# Relative difference (to max|X|, max|K|) of the fused and interconnect trajectories.
# Both integrate the same ODE with LSODA at rtol 1e-6, atol 1e-9, but take different
# steps (exact against finite-difference Jacobians), so they differ by about each
# run's own global error: a few local tolerances times the error growth (against an
# rtol 1e-10 run, each path's final X is off by 1e-5 to 1.3e-4 over 20 time units;
# benchmarks/bench_engines.py --accuracy). Measured here, max over the variants:
# X 1.7e-5 adaptive, 1.1e-5 sliding; K 1.7e-11 adaptive (the literal M barely moves
# K), 1.9e-7 sliding. X: 1e-4, the solver-accuracy bound above (6x and 9x margins).
# K: about 10x over the measured values, so a wrong gain law still fails.
TRAJECTORY_TOL = {"adaptive": 1e-4, "sliding": 1e-4}
GAIN_TOL = {"adaptive": 2e-10, "sliding": 2e-6}
VARIANTS = {
    "default": None,
    "undisturbed": {"disturbance": {"matched_std": 0.0}},
    "certain": {"uncertainty": {"enabled": False}},
}


@pytest.mark.parametrize("preset", PRESET_NAMES)
@pytest.mark.parametrize("controller", CONTROLLERS)
# The preset's own conditions by default; the other variants with -m slow.
@pytest.mark.parametrize("variant", [pytest.param(v, marks=[pytest.mark.slow] if v != "default"
                                                  else []) for v in VARIANTS])
def test_fused_and_interconnect_trajectories_agree(preset, controller, variant):
    # fei2012's sliding loop is the slowest with the interconnect engine.
    t_final = 0.2 if (preset, controller) == ("fei2012", "sliding") else 0.5
    runs = {}
    for engine in ("fused", "interconnect"):
        overrides = {"simulation": {"engine": engine}}
        if VARIANTS[variant]:
            overrides.update(VARIANTS[variant])
        loop = _loop(preset, controller, overrides, t_final)
        assert loop.engine == engine
        runs[engine] = run_closed_loop(loop)
    a, b = runs["fused"], runs["interconnect"]
    tol = TRAJECTORY_TOL[controller]
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_allclose(a.X, b.X, rtol=0, atol=tol * np.max(np.abs(a.X)))
    np.testing.assert_allclose(a.K, b.K, rtol=0,
                               atol=GAIN_TOL[controller] * np.max(np.abs(a.K)))


# ------------------------------------------------------------ Block and fuse

def _integrator(name="integ", inp="u", out="x", jac=True):
    return Block(name, inputs=(inp,), states=("x",), outputs=(out,),
                 update=lambda t, x, u, p: u,
                 update_jacobian=(lambda t, x, u, p: (np.zeros((1, 1)), np.eye(1)))
                 if jac else None)


def _gain(name="gain", inp="x", out="u"):
    return Block(name, inputs=(inp,), states=(), outputs=(out,),
                 output=lambda t, x, u, p: -2.0 * u,
                 output_jacobian=lambda t, x, u, p: (np.zeros((1, 0)), -2.0 * np.eye(1)),
                 feedthrough=True)


def test_fuse_small_loop():
    loop = fuse([_integrator(), _gain()], outputs=["x", "u"])
    q = np.array([1.5])
    np.testing.assert_array_equal(loop.rhs(0.0, q), [-3.0])
    np.testing.assert_array_equal(loop.outputs(0.0, q), [1.5, -3.0])
    np.testing.assert_array_equal(loop.jacobian(0.0, q), [[-2.0]])
    assert loop.state_names == ("integ_x",)


def test_fuse_unconnected_input():
    with pytest.raises(ValueError, match=r"block 'gain': inputs \['w'\] are nobody's output"):
        fuse([_integrator(), _gain(inp="w")], outputs=["x"])


def test_fuse_duplicate_output():
    with pytest.raises(ValueError, match="signal 'x' is an output of two blocks"):
        fuse([_integrator(), _integrator("other"), _gain()], outputs=["x"])


def test_fuse_differentiates_a_block_without_jacobian():
    # x' = u, u = -2 x: the numerical Jacobian of the integrator is exact here (linear).
    with pytest.warns(NumericalJacobianWarning, match="'integ'"):
        loop = fuse([_integrator(jac=False), _gain()], outputs=["x"])
    np.testing.assert_allclose(loop.jacobian(0.0, np.array([1.5])), [[-2.0]], rtol=1e-12)


def test_fuse_algebraic_loop():
    # Two feedthrough gains feeding each other: no order evaluates them.
    with pytest.raises(ValueError, match=r"algebraic loop through blocks \['g1', 'g2'\]"):
        fuse([_gain("g1", inp="a", out="b"), _gain("g2", inp="b", out="a")], outputs=["a"])


def test_block_nlsys_names_signals():
    sys = _integrator().nlsys()
    assert sys.name == "integ"
    assert sys.input_labels == ["u"] and sys.state_labels == ["x"]
    assert sys.output_labels == ["x"]
    static = _gain().nlsys()
    assert static.nstates == 0 and static.input_labels == ["x"]
    np.testing.assert_array_equal(static.output(0.0, [], [1.5]), [-3.0])


def test_closed_loop_blocks_nlsys_names(benchmark):
    loop = build_closed_loop(benchmark, "sliding", 0.1)
    names = [b.nlsys().name for b in loop.blocks]
    assert names == ["gyro", "reference", "disturbance", "sliding"]
    plant = loop.blocks[0].nlsys()
    assert plant.input_labels == ["ux", "uy", "fm1", "fm2", "fu1", "fu2", "fu3", "fu4"]
    assert plant.state_labels == plant.output_labels == ["x", "x_dot", "y", "y_dot"]


# ------------------------------------------------------------ engine setting

def test_invalid_engine(benchmark, raises_field):
    with raises_field(ParameterError, "simulation.engine") as info:
        benchmark.with_overrides({"simulation": {"engine": "euler"}})
    assert "fused" in str(info.value) and "interconnect" in str(info.value)


@pytest.mark.parametrize("engine", ["fused", "interconnect"])
def test_engine_round_trips(benchmark, engine):
    s = benchmark.with_overrides({"simulation": {"engine": engine}})
    text = scenario_to_toml(s)
    assert f'engine = "{engine}"' in text
    back = scenario_from_dict(tomllib.loads(text), name=s.name)
    assert back == s and back.simulation.engine == engine


def test_engine_default_is_compiled(benchmark):
    # The default engine (issue 21); the test suite compiles on first use
    # (GYROCTL_COMPILE=wait, tests/conftest.py), so the loop is compiled.
    from gyroctl.settings import SimulationSettings

    assert benchmark.simulation.engine == "compiled"
    assert SimulationSettings().engine == "compiled"
    assert build_closed_loop(benchmark, "adaptive", 0.1).engine == "compiled"


# ------------------------------------------------------------- sigma-modification

@pytest.mark.parametrize("controller", CONTROLLERS)
def test_sigma_modification_leaks_towards_the_initial_gain(controller):
    # With e = 0 and s = 0 the gain law's gradient term vanishes, so
    # vec(K^T)' = -sigma kron(M, I4) (k - k0) exactly (one matrix product: round-off).
    sigma = 0.3
    loop = _loop("benchmark", controller, {controller: {"sigma": sigma}})
    block = loop.blocks[3]
    k0 = loop.x0[8:16]
    k = k0 + np.linspace(-1.0, 1.0, 8)
    X = np.array([0.3, -1.2, 0.5, 2.0])
    u = np.concatenate([X, X])  # Xm = X: e = 0
    x = k if controller == "adaptive" else np.concatenate([k, np.zeros(2)])  # z = 0: s = 0
    dk = block.update(0.0, x, u, {})[0:8]
    expected = -sigma * np.kron(loop.design.M, np.eye(4)) @ (k - k0)
    assert_allclose(dk, expected, rtol=1e-12, atol=1e-12 * np.max(np.abs(expected)))


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_sigma_modification_jacobian_matches_central_differences(controller):
    loop = _loop("benchmark", controller, {controller: {"sigma": 0.5}})
    rng = np.random.default_rng(7)
    t, q = random_state(rng, loop)
    fused = loop.fused
    J = fused.jacobian(t, q)
    fd = np.zeros_like(J)
    for j in range(len(q)):
        h = 1e-6 * max(1.0, abs(q[j]))
        qp, qm = q.copy(), q.copy()
        qp[j] += h
        qm[j] -= h
        fd[:, j] = (fused.rhs(t, qp) - fused.rhs(t, qm)) / (2 * h)
    # The leakage is linear in K, so it adds no truncation error; the tolerance is the
    # round-off of a central difference, eps |f| / h with |f| <= 1e4 and h >= 1e-6,
    # i.e. about 1e-6 of max|J| with a generous margin.
    assert_allclose(J, fd, rtol=0, atol=1e-6 * np.max(np.abs(J)))


def test_sigma_must_be_nonnegative():
    with pytest.raises(ParameterError) as info:
        _loop("benchmark", "adaptive", {"adaptive": {"sigma": -1.0}})
    assert info.value.field == "adaptive.sigma"


def test_a_feedthrough_block_without_output_jacobian_is_differentiated():
    gain = Block("gain_fd", inputs=("x",), states=(), outputs=("u",),
                 output=lambda t, x, u, p: -2.0 * u, feedthrough=True)
    with pytest.warns(NumericalJacobianWarning, match="'gain_fd'"):
        loop = fuse([_integrator(), gain], outputs=["x"])
    np.testing.assert_allclose(loop.jacobian(0.0, np.array([1.5])), [[-2.0]], rtol=1e-12)
