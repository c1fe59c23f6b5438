"""The drive-train lab's decoupling condition (textbook problem 7), from first principles.

The five-bar parallelogram: links 1 (angle q1, length l1) and 2 (angle q2, length l2) from the base, link 3
(angle q1) from the end of link 2, link 4 (angle q2) from the end of link 1, its centre of mass lc4 *behind*
that joint (the counterweight side).  With u(θ) = (cos θ, sin θ) the centres of mass are

    r1 = lc1 u(q1),  r2 = lc2 u(q2),  r3 = l2 u(q2) + lc3 u(q1),  r4 = l1 u(q1) − lc4 u(q2),

and every body turns at q̇1 (links 1, 3) or q̇2 (links 2, 4), so K = ½ q̇ᵀ D q̇ gives

    d11 = m1 lc1² + m3 lc3² + m4 l1² + I1 + I3,   d22 = m2 lc2² + m3 l2² + m4 lc4² + I2 + I4,
    d12 = (m3 lc3 l2 − m4 lc4 l1) cos(q2 − q1),

and, with K12 = m3 lc3 l2 − m4 lc4 l1, c112 = ∂d12/∂q1 = K12 sin(q2 − q1), c221 = ∂d12/∂q2 = −K12 sin(q2 − q1),
every other c_ijk = 0.  When m3 lc3 l2 = m4 lc4 l1, D is diagonal and constant, every c_ijk vanishes, and
τ1 = d11 q̈1 + φ1(q1), τ2 = d22 q̈2 + φ2(q2): the equations decouple.

These closed forms are written here, independently of the code, and compared with POST /api/evaluate
(D, τ and its optional ``christoffel``), with Christoffel symbols from central differences of the served D,
and with :func:`app.numeric.dynamics.christoffel_symbols`.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.model import load_robot
from app.numeric.compile import compile_robot
from app.numeric.dynamics import christoffel_symbols, inertia_matrix

from .support import assert_problem, open_client

FIVE_BAR = "five-bar-parallelogram"
DEFAULTS = load_robot(FIVE_BAR).parameters


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    with open_client(tmp_path_factory.mktemp("drive-train-cache")) as c:
        yield c


def five_bar_parameters(rng: np.random.Generator, decoupled: bool) -> dict[str, float]:
    """Random lengths and masses for the parallelogram (l3 = l1, l4 = l2), satisfying m3 lc3 l2 = m4 lc4 l1 or not."""
    l1, l2 = rng.uniform(0.2, 1.5, 2)
    m3, m4 = rng.uniform(0.2, 5.0, 2)
    lc3 = rng.uniform(0.05, 1.0) * l1
    if decoupled:
        lc4 = m3 * lc3 * l2 / (m4 * l1)
    else:
        lc4 = m3 * lc3 * l2 / (m4 * l1) * rng.choice([rng.uniform(0.2, 0.8), rng.uniform(1.25, 3.0)])
    return {"l1": l1, "l2": l2, "l3": l1, "l4": l2, "m3": m3, "lc3": lc3, "m4": m4, "lc4": lc4}


def closed_form_D(p: dict[str, float], q) -> np.ndarray:
    v = {**DEFAULTS, **p}
    d11 = v["m1"] * v["lc1"] ** 2 + v["m3"] * v["lc3"] ** 2 + v["m4"] * v["l1"] ** 2 + v["I1"] + v["I3"]
    d22 = v["m2"] * v["lc2"] ** 2 + v["m3"] * v["l2"] ** 2 + v["m4"] * v["lc4"] ** 2 + v["I2"] + v["I4"]
    d12 = (v["m3"] * v["lc3"] * v["l2"] - v["m4"] * v["lc4"] * v["l1"]) * math.cos(q[1] - q[0])
    return np.array([[d11, d12], [d12, d22]])


def closed_form_christoffel(p: dict[str, float], q) -> np.ndarray:
    """c[i-1, j-1, k-1] = c_ijk of the five-bar."""
    v = {**DEFAULTS, **p}
    k12 = v["m3"] * v["lc3"] * v["l2"] - v["m4"] * v["lc4"] * v["l1"]
    c = np.zeros((2, 2, 2))
    c[0, 0, 1] = k12 * math.sin(q[1] - q[0])   # c112
    c[1, 1, 0] = -k12 * math.sin(q[1] - q[0])  # c221
    return c


def evaluate(client, q, parameters, qd=None, qdd=None, robot=FIVE_BAR, christoffel=True) -> dict:
    body = {"robot": robot, "q": list(map(float, q)), "parameters": parameters, "christoffel": christoffel}
    if qd is not None:
        body["qd"] = list(map(float, qd))
    if qdd is not None:
        body["qdd"] = list(map(float, qdd))
    response = client.post("/api/evaluate", json=body)
    assert response.status_code == 200, response.text
    return response.json()


def served_christoffel(answer: dict, n: int = 2) -> np.ndarray:
    c = np.full((n, n, n), np.nan)
    for item in answer["christoffel"]:
        c[item["i"] - 1, item["j"] - 1, item["k"] - 1] = item["value"]
    assert not np.isnan(c).any(), "every c_ijk is given"
    assert len(answer["christoffel"]) == n ** 3
    return c


def christoffel_by_differences(client, q, parameters, step: float = 1e-5) -> np.ndarray:
    """c_ijk = ½(∂d_kj/∂q_i + ∂d_ki/∂q_j − ∂d_ij/∂q_k), the partial derivatives by central differences of the served D."""
    n = len(q)
    dD = np.zeros((n, n, n))  # dD[m] = ∂D/∂q_m
    for m in range(n):
        e = np.zeros(n)
        e[m] = step
        plus = np.array(evaluate(client, np.add(q, e), parameters, christoffel=False)["D"])
        minus = np.array(evaluate(client, np.subtract(q, e), parameters, christoffel=False)["D"])
        dD[m] = (plus - minus) / (2 * step)
    return np.array([[[0.5 * (dD[i][k, j] + dD[j][k, i] - dD[k][i, j]) for k in range(n)] for j in range(n)] for i in range(n)])


@pytest.mark.parametrize("seed", range(6))
def test_decoupled_five_bar_has_diagonal_constant_D_and_no_christoffel_symbols(client, seed):
    rng = np.random.default_rng(seed)
    p = five_bar_parameters(rng, decoupled=True)
    assert math.isclose(p["m3"] * p["lc3"] * p["l2"], p["m4"] * p["lc4"] * p["l1"], rel_tol=1e-12)
    q = rng.uniform(-math.pi, math.pi, 2)
    answer = evaluate(client, q, p)
    D = np.array(answer["D"])
    assert D[0][1] == 0.0 and D[1][0] == 0.0  # exactly: the page shows "0"
    np.testing.assert_allclose(D, closed_form_D(p, q), rtol=1e-12, atol=1e-12)
    assert all(item["value"] == 0.0 for item in answer["christoffel"]), answer["christoffel"]
    # D is constant: the same at another configuration
    other = evaluate(client, rng.uniform(-math.pi, math.pi, 2), p)
    np.testing.assert_allclose(other["D"], D, rtol=1e-12, atol=1e-12)
    # and the equations decouple: τ1 ignores q2, q̇2, q̈2 and τ2 ignores q1, q̇1, q̈1
    qd, qdd = rng.uniform(-2, 2, 2), rng.uniform(-2, 2, 2)
    tau = evaluate(client, q, p, qd, qdd)["tau"]
    moved2 = evaluate(client, [q[0], q[1] + 0.7], p, [qd[0], -3 * qd[1]], [qdd[0], qdd[1] + 1.5])["tau"]
    moved1 = evaluate(client, [q[0] - 0.9, q[1]], p, [2 * qd[0] + 1, qd[1]], [qdd[0] - 2, qdd[1]])["tau"]
    assert math.isclose(moved2[0], tau[0], rel_tol=1e-9, abs_tol=1e-9)
    assert math.isclose(moved1[1], tau[1], rel_tol=1e-9, abs_tol=1e-9)


@pytest.mark.parametrize("seed", range(6))
def test_coupled_five_bar_matches_the_closed_form(client, seed):
    rng = np.random.default_rng(100 + seed)
    p = five_bar_parameters(rng, decoupled=False)
    k12 = p["m3"] * p["lc3"] * p["l2"] - p["m4"] * p["lc4"] * p["l1"]
    assert abs(k12) > 1e-3
    q = rng.uniform(-math.pi, math.pi, 2)
    if abs(math.sin(q[1] - q[0])) < 0.2 or abs(math.cos(q[1] - q[0])) < 0.2:
        q[1] = q[0] + 0.9  # keep both sin and cos of q2 − q1 clearly away from 0
    answer = evaluate(client, q, p)
    D = np.array(answer["D"])
    assert math.isclose(D[0][1], k12 * math.cos(q[1] - q[0]), rel_tol=1e-10)
    assert D[0][1] != 0.0
    np.testing.assert_allclose(D, closed_form_D(p, q), rtol=1e-10, atol=1e-12)
    c = served_christoffel(answer)
    np.testing.assert_allclose(c, closed_form_christoffel(p, q), rtol=1e-9, atol=1e-12)
    assert np.abs(c).max() > 1e-3
    np.testing.assert_allclose(c, christoffel_by_differences(client, q, p), rtol=1e-5, atol=1e-7)


def test_the_default_five_bar_decouples_at_lc4_of_the_condition(client):
    """The lab's Decouple button sets lc4 = m3 lc3 l2 / (m4 l1); with the robot file's values that is 0.2 (its description)."""
    v = DEFAULTS
    lc4 = v["m3"] * v["lc3"] * v["l2"] / (v["m4"] * v["l1"])
    assert math.isclose(lc4, 2.0 * 0.3 * 0.3 / (1.5 * 0.6))
    q = [0.4, 1.3]
    coupled = evaluate(client, q, {})
    assert math.isclose(coupled["D"][0][1], (2.0 * 0.3 * 0.3 - 1.5 * 0.1 * 0.6) * math.cos(0.9), rel_tol=1e-12)
    decoupled = evaluate(client, q, {"lc4": lc4})
    assert decoupled["D"][0][1] == 0.0 and all(item["value"] == 0.0 for item in decoupled["christoffel"])


def test_the_other_two_drives(client):
    """Direct drive: c121 = c211 = c221 = h, c112 = −h, h = −m2 l1 lc2 s2 (problem 8); remote drive:
    d12 = m2 l1 lc2 cos(q2 − q1) (problem 7), c112 = ∂d12/∂q1, c221 = ∂d12/∂q2."""
    v = load_robot("planar-2r").parameters
    q = [0.3, 1.1]
    h = -v["m2"] * v["l1"] * v["lc2"] * math.sin(q[1])
    expected = np.zeros((2, 2, 2))
    expected[0, 1, 0] = expected[1, 0, 0] = expected[1, 1, 0] = h
    expected[0, 0, 1] = -h
    np.testing.assert_allclose(served_christoffel(evaluate(client, q, {}, robot="planar-2r")), expected, atol=1e-12)

    answer = evaluate(client, q, {}, robot="planar-2r-remote")
    k = v["m2"] * v["l1"] * v["lc2"]
    assert math.isclose(answer["D"][0][1], k * math.cos(q[1] - q[0]), rel_tol=1e-12)
    expected = np.zeros((2, 2, 2))
    expected[0, 0, 1] = k * math.sin(q[1] - q[0])
    expected[1, 1, 0] = -k * math.sin(q[1] - q[0])
    np.testing.assert_allclose(served_christoffel(answer), expected, atol=1e-12)


def test_christoffel_is_optional_and_strict(client):
    plain = client.post("/api/evaluate", json={"robot": FIVE_BAR, "q": [0.1, 0.2]}).json()
    assert "christoffel" not in plain  # the contract's answer is unchanged unless asked
    assert_problem(client.post("/api/evaluate", json={"robot": FIVE_BAR, "q": [0.1, 0.2], "christoffel": "yes"}), 422, loc_prefix=["christoffel"])
    spec = client.get("/api/robots/planar-2r").json()
    spec.pop("links"), spec.pop("bodies", None)
    no_links = client.post("/api/evaluate", json={"robot": spec, "q": [0.1, 0.2], "christoffel": True})
    assert no_links.status_code == 200 and "christoffel" not in no_links.json() and "D" not in no_links.json()


@pytest.mark.parametrize("robot_id", ["planar-2r", "planar-2r-remote", FIVE_BAR, "puma560"])
def test_numeric_christoffel_symbols_equal_differences_of_D(robot_id):
    """The numeric core: christoffel_symbols against central differences of inertia_matrix, at a random q."""
    model = compile_robot(load_robot(robot_id))
    rng = np.random.default_rng(7)
    q = rng.uniform(-1.0, 1.0, model.n)
    step = 1e-5
    dD = []
    for m in range(model.n):
        e = np.zeros(model.n)
        e[m] = step
        dD.append((inertia_matrix(model, q + e) - inertia_matrix(model, q - e)) / (2 * step))
    n = model.n
    expected = np.array([[[0.5 * (dD[i][k, j] + dD[j][k, i] - dD[k][i, j]) for k in range(n)] for j in range(n)] for i in range(n)])
    np.testing.assert_allclose(christoffel_symbols(model, q), expected, rtol=1e-6, atol=1e-7)
