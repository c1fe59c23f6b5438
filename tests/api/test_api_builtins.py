"""Every endpoint for every built-in robot, values cross-checked against the core's numeric path.

One app (2 workers, a 300 s derivation limit) serves the whole module; the 18
derivations (kinematics and dynamics of the 9 built-in robots) are requested
concurrently once, up front, so the two worker processes are kept busy
(PUMA 560, Stanford and articulated-6R dynamics take 10-30 s each).  The
answers are then checked one test per robot and quantity:

* /api/kinematics: A_i, T0^n and the Jacobian, read back with
  ``parse_expression`` and lambdified with the robot's parameters, against
  ``NumericRobot.frames_and_jacobian`` at random q; |det| of the task rows
  against the singularity expression;
* /api/dynamics: D, C, φ, τ against ``NumericRobot.inertia_matrix``,
  ``coriolis_matrix``, ``gravity_vector``, ``rnea``; C against the
  Christoffel symbols (C_kj = Σ_i c_ijk q̇_i); V against ``potential_energy``
  (up to a constant);
* /api/evaluate against ``app.numeric.evaluate.evaluate``;
* /api/robots and /api/robots/{id} against the YAML files.
"""

from __future__ import annotations

import concurrent.futures
import time

import numpy as np
import pytest

from app.api.schemas import DynamicsResponse, EvaluateResponse, KinematicsResponse, RobotSummary
from app.model import load_robot
from app.model.spec import builtin_robot_ids, builtin_spec
from app.numeric.evaluate import evaluate
from app.numeric.metrics import choose_task_rows
from app.numeric.numeric_robot import NumericRobot

from .support import (
    assert_same_answer,
    assert_secure_headers,
    close,
    expressions_function,
    matrix_function,
    open_client,
    random_configuration,
    read_back,
)

ROBOTS = builtin_robot_ids()
# the real arms of the library (7-axis arms' singularity analysis has its own budget) are checked against
# independent oracles in tests/symbolic/test_library_arms.py; here the textbook robots' whole derivations
LIBRARY_ARMS = {"ur5e", "ur20", "panda", "kuka-iiwa14", "kinova-gen3", "abb-irb120"}
DERIVED = [r for r in ROBOTS if r not in LIBRARY_ARMS]
KINDS = ("kinematics", "dynamics")
CONFIGURATIONS = 3
DERIVATION_WAIT = 900.0  # bound on the whole up-front batch (it takes about 60 s on 2 cores)
# longest first, so both workers stay busy
ORDER = ["articulated-6r-spherical-wrist", "puma560", "stanford"]


@pytest.fixture(scope="module")
def service(tmp_path_factory):
    """(client, {(robot_id, kind): response}) with every derivation of every built-in robot done once."""
    cache = tmp_path_factory.mktemp("builtins-cache")
    with open_client(cache, derive_timeout=300.0, workers=2, queue_size=32) as client:
        jobs = [(r, "dynamics") for r in ORDER] + [(r, k) for r in ORDER for k in ("kinematics",)]
        jobs += [(r, k) for r in DERIVED if r not in ORDER for k in KINDS]
        started = time.monotonic()
        with concurrent.futures.ThreadPoolExecutor(max_workers=len(jobs)) as pool:
            futures = {}
            for robot_id, kind in jobs:
                futures[(robot_id, kind)] = pool.submit(client.post, f"/api/{kind}", json={"robot": robot_id})
                time.sleep(0.02)  # keep the submission order (pebble serves its queue in order)
            done, pending = concurrent.futures.wait(futures.values(), timeout=DERIVATION_WAIT)
            assert not pending, "derivations did not finish in time"
            answers = {key: future.result() for key, future in futures.items()}
        elapsed = time.monotonic() - started
        yield client, answers, elapsed


@pytest.fixture(scope="module")
def numeric():
    cache: dict[str, NumericRobot] = {}

    def get(robot_id: str) -> NumericRobot:
        if robot_id not in cache:
            cache[robot_id] = NumericRobot.from_robot(load_robot(robot_id))
        return cache[robot_id]

    return get


def answer(service, robot_id: str, kind: str) -> dict:
    _, answers, _ = service
    response = answers[(robot_id, kind)]
    assert response.status_code == 200, (robot_id, kind, response.status_code, response.text[:1000])
    assert response.headers["content-type"].startswith("application/json")
    assert_secure_headers(response)
    return response.json()


def rng_for(robot_id: str, salt: int = 0) -> np.random.Generator:
    return np.random.default_rng([sum(map(ord, robot_id)), salt])


# ---------------------------------------------------------------------------
# robots
# ---------------------------------------------------------------------------


def test_robot_list_names_every_builtin(service):
    client, _, _ = service
    response = client.get("/api/robots")
    assert response.status_code == 200
    body = response.json()
    assert [item["id"] for item in body] == ROBOTS
    for item in body:
        RobotSummary.model_validate(item)
        robot = load_robot(item["id"])
        assert (item["name"], item["dof"], item["convention"], item["description"]) == (
            robot.name, robot.dof, robot.convention, robot.description)
    assert {"planar-2r", "cartesian-3p", "articulated-6r-spherical-wrist", "planar-2r-remote",
            "five-bar-parallelogram", "puma560", "stanford", "scara"} <= set(ROBOTS)


@pytest.mark.parametrize("robot_id", ROBOTS)
def test_robot_spec_is_the_yaml_file(service, robot_id):
    client, _, _ = service
    response = client.get(f"/api/robots/{robot_id}")
    assert response.status_code == 200
    assert response.json() == builtin_spec(robot_id)


# ---------------------------------------------------------------------------
# kinematics
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("robot_id", DERIVED)
def test_kinematics_values(service, numeric, robot_id):
    body = answer(service, robot_id, "kinematics")
    KinematicsResponse.model_validate(body)
    robot = load_robot(robot_id)
    model = numeric(robot_id)
    n = robot.dof
    variables = list(model.joint_names)
    assert body["joint_variables"] == variables
    assert len(body["A"]) == n
    assert (body["T"]["rows"], body["T"]["cols"]) == (4, 4)
    assert (body["jacobian"]["rows"], body["jacobian"]["cols"]) == (6, n)
    assert body["steps"] and all(step["title"] and step["latex"] for step in body["steps"])
    for matrix in [*body["A"], body["T"], body["jacobian"]]:
        assert len(matrix["entries"]) == matrix["rows"] and all(len(row) == matrix["cols"] for row in matrix["entries"])
        assert matrix["latex"].startswith("\\begin{bmatrix}")

    parameters = model.parameters
    A = [matrix_function(a, variables, parameters) for a in body["A"]]
    T = matrix_function(body["T"], variables, parameters)
    J = matrix_function(body["jacobian"], variables, parameters)
    det = expressions_function([body["singularity"]["expression"]["expr"]], variables, parameters)
    factors = expressions_function([f["expr"] for f in body["singularity"]["factors"]] or ["1"], variables, parameters)
    rng = rng_for(robot_id)
    samples = [random_configuration(rng, model.limits) for _ in range(8)]
    rows_in_use = sorted({r for q in samples for r in range(6) if np.any(np.abs(model.jacobian(q)[r]) > 1e-9)})
    task_rows = list(choose_task_rows(rows_in_use, n))
    for q in samples[:CONFIGURATIONS]:
        frames, jacobian = model.frames_and_jacobian(q)
        product = np.eye(4)
        for i, a in enumerate(A):
            product = product @ a(*q)
            assert close(product, frames[i]), (robot_id, i + 1, q)
        assert close(T(*q), frames[-1]), (robot_id, q)
        assert close(J(*q), jacobian), (robot_id, q, J(*q) - jacobian)
        if len(task_rows) == n:
            # the singularity expression is det of the task rows (up to sign), e.g. l1 l2 s2, q3^2 s2 s5
            expected = abs(np.linalg.det(jacobian[task_rows]))
            assert close(abs(det(*q)[0]), expected, rtol=1e-6), (robot_id, q, det(*q), expected)
        # every factor of the determinant is nonzero where the determinant is
        if abs(det(*q)[0]) > 1e-9:
            assert np.all(np.abs(factors(*q)) > 0)


@pytest.mark.parametrize("robot_id", DERIVED)
def test_kinematics_of_the_spec_equals_that_of_the_id(service, robot_id):
    """{"robot": spec} (the GET /api/robots/{id} answer) and {"robot": id} are the same robot (and one cache entry)."""
    client, _, _ = service
    spec = client.get(f"/api/robots/{robot_id}").json()
    computed = client.app.state.workers.computed
    response = client.post("/api/kinematics", json={"robot": spec})
    assert response.status_code == 200, response.text[:500]
    assert response.json() == answer(service, robot_id, "kinematics")
    assert client.app.state.workers.computed == computed  # answered from the cache


# ---------------------------------------------------------------------------
# dynamics
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("robot_id", DERIVED)
def test_dynamics_values(service, numeric, robot_id):
    robot = load_robot(robot_id)
    if not robot.has_dynamics:
        _, answers, _ = service
        assert answers[(robot_id, "dynamics")].status_code == 422
        return
    body = answer(service, robot_id, "dynamics")
    DynamicsResponse.model_validate(body)
    model = numeric(robot_id)
    n = robot.dof
    names = list(model.joint_names)
    dots = [f"{q}_dot" for q in names]
    ddots = [f"{q}_ddot" for q in names]
    assert (body["D"]["rows"], body["D"]["cols"]) == (n, n)
    assert (body["C"]["rows"], body["C"]["cols"]) == (n, n)
    assert len(body["phi"]) == n and len(body["tau"]) == n
    assert body["steps"]

    parameters = model.parameters
    D = matrix_function(body["D"], names, parameters)
    C = matrix_function(body["C"], names + dots, parameters)
    phi = expressions_function([e["expr"] for e in body["phi"]], names, parameters)
    tau = expressions_function([e["expr"] for e in body["tau"]], names + dots + ddots, parameters)
    V = expressions_function([body["V"]["expr"]], names, parameters)
    christoffel = []
    for c in body["christoffel"]:
        assert 1 <= c["i"] <= n and 1 <= c["j"] <= n and 1 <= c["k"] <= n, c
        assert read_back(c["expr"]) != 0, c
        christoffel.append((c["i"] - 1, c["j"] - 1, c["k"] - 1, expressions_function([c["expr"]], names, parameters)))
    indices = {(i, j, k) for i, j, k, _ in christoffel}
    assert all((j, i, k) in indices for i, j, k in indices), "c_ijk = c_jik"

    rng = rng_for(robot_id, 1)
    reference_q = random_configuration(rng, model.limits)
    for _ in range(CONFIGURATIONS):
        q = random_configuration(rng, model.limits)
        qd = list(rng.uniform(-1.0, 1.0, n))
        qdd = list(rng.uniform(-1.0, 1.0, n))
        assert close(D(*q), model.inertia_matrix(q)), (robot_id, q)
        assert close(C(*q, *qd), model.coriolis_matrix(q, qd)), (robot_id, q, qd)
        assert close(phi(*q), model.gravity_vector(q)), (robot_id, q)
        assert close(tau(*q, *qd, *qdd), model.rnea(q, qd, qdd)), (robot_id, q, qd, qdd)
        from_symbols = np.zeros((n, n))
        for i, j, k, c in christoffel:
            from_symbols[k, j] += c(*q)[0] * qd[i]
        assert close(from_symbols, model.coriolis_matrix(q, qd)), (robot_id, q, qd)
        difference = V(*q)[0] - V(*reference_q)[0]
        assert close(difference, model.potential_energy(q) - model.potential_energy(reference_q)), robot_id


# ---------------------------------------------------------------------------
# evaluate
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("robot_id", ROBOTS)
def test_evaluate_values(service, numeric, robot_id):
    client, _, _ = service
    robot = load_robot(robot_id)
    model = numeric(robot_id)
    rng = rng_for(robot_id, 2)
    for _ in range(CONFIGURATIONS):
        q = random_configuration(rng, model.limits)
        qd = [float(x) for x in rng.uniform(-1.0, 1.0, robot.dof)]
        qdd = [float(x) for x in rng.uniform(-1.0, 1.0, robot.dof)]
        response = client.post("/api/evaluate", json={"robot": robot_id, "q": q, "qd": qd, "qdd": qdd})
        assert response.status_code == 200, response.text[:1000]
        assert_secure_headers(response)
        body = response.json()
        EvaluateResponse.model_validate(body)
        assert_same_answer(body, evaluate(robot, q, qd, qdd))
        frames, J = model.frames_and_jacobian(q)
        assert close(body["frames"], frames) and close(body["T"], frames[-1]) and close(body["jacobian"], J)
        if robot.has_dynamics:
            assert close(body["tau"], model.rnea(q, qd, qdd))
            assert close(body["D"], model.inertia_matrix(q))
        else:
            assert "D" not in body and "tau" not in body
    # defaults: qd = qdd = 0, so tau is the gravity vector
    q = random_configuration(rng, model.limits)
    body = client.post("/api/evaluate", json={"robot": robot_id, "q": q}).json()
    assert_same_answer(body, evaluate(robot, q))
    if robot.has_dynamics:
        assert close(body["tau"], body["gravity"])


@pytest.mark.parametrize("robot_id", ROBOTS)
def test_evaluate_with_a_spec_and_parameter_overrides(service, numeric, robot_id):
    client, _, _ = service
    robot = load_robot(robot_id)
    model = numeric(robot_id)
    q = random_configuration(rng_for(robot_id, 3), model.limits)
    spec = client.get(f"/api/robots/{robot_id}").json()
    by_spec = client.post("/api/evaluate", json={"robot": spec, "q": q})
    by_id = client.post("/api/evaluate", json={"robot": robot_id, "q": q})
    assert by_spec.status_code == by_id.status_code == 200
    assert_same_answer(by_spec.json(), by_id.json())  # to round-off: a kernel may be installed between the two
    name, value = sorted(model.parameters.items())[0]
    overrides = {name: value * 1.5 + 0.25}
    response = client.post("/api/evaluate", json={"robot": robot_id, "q": q, "parameters": overrides})
    assert response.status_code == 200, response.text[:500]
    assert_same_answer(response.json(), evaluate(robot, q, parameters=overrides))
    changed = NumericRobot.from_robot(robot, overrides)
    assert close(response.json()["T"], changed.end_pose(q))


def test_the_batch_of_derivations_took_a_bounded_time(service):
    """All 18 derivations of the built-in robots, 2 workers: about a minute here (the bound is generous)."""
    _, answers, elapsed = service
    assert all(r.status_code in (200, 422) for r in answers.values())
    assert elapsed < 600, elapsed


# ---------------------------------------------------------------------------
# check
# ---------------------------------------------------------------------------

HEAVY = set(ORDER)  # checking their Christoffel symbols and torques takes minutes: kinematics, D and phi only
ANSWER_LIMIT = 200  # characters (CheckRequest.answer)


def _short(text: str, limit: int = ANSWER_LIMIT - 10) -> bool:
    return len(text) <= limit


def _check_targets(service, robot_id: str) -> list[tuple[str, str, bool]]:
    """(target, dhlab's own entry, also send a wrong answer?) for one robot, each entry short enough to send."""
    robot = load_robot(robot_id)
    n = robot.dof
    heavy = robot_id in HEAVY
    kinematics = answer(service, robot_id, "kinematics")
    targets = []

    def first(matrix: dict, name: str, refute: bool = True):
        for i, row in enumerate(matrix["entries"]):
            for j, cell in enumerate(row):
                if _short(cell) and read_back(cell).free_symbols:
                    targets.append((f"{name}[{i + 1},{j + 1}]", cell, refute))
                    return

    first(kinematics["T"], "T")
    first(kinematics["A"][-1], f"A{n}", refute=not heavy)
    first(kinematics["A"][0], "T0_1", refute=not heavy)
    first(kinematics["jacobian"], "J")
    if _short(kinematics["singularity"]["expression"]["expr"]):
        targets.append(("det", kinematics["singularity"]["expression"]["expr"], not heavy))
    if robot.has_dynamics:
        dynamics = answer(service, robot_id, "dynamics")
        first(dynamics["D"], "D")
        shorts = [(k, e["expr"]) for k, e in enumerate(dynamics["phi"]) if _short(e["expr"]) and read_back(e["expr"]).free_symbols]
        if shorts:
            targets.append((f"phi[{shorts[0][0] + 1}]", shorts[0][1], not heavy))
        if not heavy:
            if _short(dynamics["V"]["expr"]):
                targets.append(("V", dynamics["V"]["expr"], True))
            for c in dynamics["christoffel"][:1]:
                if _short(c["expr"]):
                    targets.append((f"c[{c['i']},{c['j']},{c['k']}]", c["expr"], True))
            shorts = [(k, e["expr"]) for k, e in enumerate(dynamics["tau"]) if _short(e["expr"])]
            if shorts:
                targets.append((f"tau[{shorts[0][0] + 1}]", shorts[0][1], True))
    return targets


def _value_at(text: str, point: dict[str, float]) -> float:
    import sympy

    expr = read_back(text).xreplace({sympy.Symbol(k, real=True): sympy.Float(v) for k, v in point.items()})
    return float(sympy.N(expr))


@pytest.mark.parametrize("robot_id", DERIVED)
def test_check_accepts_dhlab_answers_and_refutes_wrong_ones(service, robot_id):
    """POST /api/check for every robot: dhlab's own entries (T, A_n, T0^1, J, det, D, φ, V, c, τ) are correct;
    the entry plus 1 is wrong, with a counterexample whose numbers are the entry's and the entry's plus 1."""
    from app.api.schemas import CheckResponse

    client, _, _ = service
    targets = _check_targets(service, robot_id)
    assert len(targets) >= 5, targets
    requests = []
    for target, entry, refute in targets:
        requests.append((target, entry, True))
        if refute:
            requests.append((target, entry, False))
    with concurrent.futures.ThreadPoolExecutor(max_workers=4) as pool:
        futures = [pool.submit(client.post, "/api/check",
                               json={"robot": robot_id, "target": t, "answer": e if right else f"{e} + 1"})
                   for t, e, right in requests]
        responses = [f.result(timeout=600) for f in futures]
    for (target, entry, right), response in zip(requests, responses):
        assert response.status_code == 200, (robot_id, target, right, response.text[:300])
        body = response.json()
        CheckResponse.model_validate(body)
        assert body["hint"]
        for key in ("expected", "answer", "difference"):
            read_back(body[key]["expr"])
        if right:
            assert body["correct"] is True and body["counterexample"] is None, (robot_id, target, body)
            assert read_back(body["difference"]["expr"]) == 0
            continue
        assert body["correct"] is False, (robot_id, target)
        example = body["counterexample"]
        assert example is not None
        point = {**example["q"], **example["parameters"]}
        assert close(example["expected"], _value_at(entry, point), rtol=1e-6), (robot_id, target, example)
        assert close(example["answer"], example["expected"] + 1.0, rtol=1e-6), (robot_id, target, example)
