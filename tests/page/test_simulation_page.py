"""The simulation and plots panel under the 3D view (issue 5, part 3), in Chromium against a live ``dhlab serve``.

Oracles written here, not taken from the code under test: the planar 2R's textbook equations of motion
(Spong's D(q), Christoffel terms and φ(q) with the robot file's parameter values) integrated by scipy's
``solve_ivp``; its kinetic and potential energy from the same closed forms; the computed-torque error law
e(t) = e0 (1 + ω_n t) e^(−ω_n t) of ë + 2 ω_n ė + ω_n² e = 0 from rest; the manipulability l1 l2 |sin q2| and
the singular values of the closed-form 2 × 2 Jacobian along a sweep; and the reach l1 + l2 of the workspace.
What the 3D view shows is read back from the server's scene for the tab (``scene_of``).
"""

from __future__ import annotations

import base64
import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from app.model import load_robot
from app.numeric.numeric_robot import NumericRobot
from tests.oracles import NumericDHRobot, first_principles_jacobian

from .support import SCREENSHOTS, get_json, scene_of, wait_until
from .test_page import open_page, set_joint, sid_of, slider_values, wait_for_robot, wait_for_scene

TIMEOUT = 60_000
PLANAR = load_robot("planar-2r")
P = {name: float(value) for name, value in PLANAR.parameters.items()}
START = [0.3, 0.9]
FALL_SECONDS = 5  # long enough to look and pause on a loaded machine


# ---- the planar 2R in closed form (Spong, ch. 7: two-link planar arm, centres of mass at lc1, lc2) ----

def inertia_matrix(q):
    c2 = math.cos(q[1])
    d11 = P["m1"] * P["lc1"] ** 2 + P["m2"] * (P["l1"] ** 2 + P["lc2"] ** 2 + 2 * P["l1"] * P["lc2"] * c2) + P["I1"] + P["I2"]
    d12 = P["m2"] * (P["lc2"] ** 2 + P["l1"] * P["lc2"] * c2) + P["I2"]
    d22 = P["m2"] * P["lc2"] ** 2 + P["I2"]
    return np.array([[d11, d12], [d12, d22]])


def coriolis_times_qd(q, qd):
    h = -P["m2"] * P["l1"] * P["lc2"] * math.sin(q[1])  # c121 = c211 = c221 = h, c112 = −h
    return np.array([2 * h * qd[0] * qd[1] + h * qd[1] ** 2, -h * qd[0] ** 2])


def gravity(q):
    g = P["g"]
    c1, c12 = math.cos(q[0]), math.cos(q[0] + q[1])
    return np.array([(P["m1"] * P["lc1"] + P["m2"] * P["l1"]) * g * c1 + P["m2"] * P["lc2"] * g * c12, P["m2"] * P["lc2"] * g * c12])


def kinetic(q, qd):
    qd = np.asarray(qd)
    return 0.5 * qd @ inertia_matrix(q) @ qd


def potential(q):
    """Gravity along −y, zero at the base origin: the centres of mass at heights lc1 s1 and l1 s1 + lc2 s12."""
    s1, s12 = math.sin(q[0]), math.sin(q[0] + q[1])
    return P["g"] * (P["m1"] * P["lc1"] * s1 + P["m2"] * (P["l1"] * s1 + P["lc2"] * s12))


def free_fall(q0, t_end):
    """q(t_end) of τ = 0 from rest at q0: D q̈ = −C q̇ − φ, integrated by scipy (DOP853, tight tolerances)."""
    def rhs(_, x):
        q, qd = x[:2], x[2:]
        qdd = np.linalg.solve(inertia_matrix(q), -coriolis_times_qd(q, qd) - gravity(q))
        return np.concatenate([qd, qdd])

    solution = solve_ivp(rhs, (0.0, t_end), [*q0, 0.0, 0.0], method="DOP853", rtol=1e-11, atol=1e-12)
    assert solution.success
    return solution.y[:2, -1]


def planar_jacobian(q):
    s1, c1, s12, c12 = math.sin(q[0]), math.cos(q[0]), math.sin(q[0] + q[1]), math.cos(q[0] + q[1])
    l1, l2 = P["l1"], P["l2"]
    return np.array([[-l1 * s1 - l2 * s12, -l2 * s12], [l1 * c1 + l2 * c12, l2 * c12]])


# ---- page helpers ----

def open_planar(page, q=START):
    open_page(page, f"#robot=planar-2r&q={q[0]},{q[1]}")
    wait_for_robot(page, "Planar 2R", 2)
    page.locator("#simulation .sim-play").wait_for(timeout=TIMEOUT)


def simulation(page, expression: str):
    return page.evaluate(f"(() => {{ const s = window.dhlab.simulation; return {expression}; }})()")


def set_field(page, selector: str, value) -> None:
    box = page.locator(selector)
    box.fill(str(value))
    box.dispatch_event("change")


def wait_status(page, *statuses: str, timeout: float = TIMEOUT) -> None:
    page.wait_for_function("(statuses) => statuses.includes(window.dhlab.simulation.status)", arg=list(statuses), timeout=timeout)


def dismiss_viser_notice(page) -> None:
    """viser's "software WebGL" notice covers part of the 3D view in headless Chromium; close it for screenshots."""
    close = page.frame_locator("#viewer").locator(".mantine-Notification-closeButton").first
    try:
        close.wait_for(timeout=10_000)
        close.click(timeout=10_000)
        close.wait_for(state="detached", timeout=10_000)
    except Exception:  # noqa: BLE001 - the notice may not be shown (a GPU), or already gone
        pass


def sample_index(result, t: float) -> int:
    times = np.array(result["t"])
    index = int(np.argmin(np.abs(times - t)))
    assert abs(times[index] - t) < 1e-9, "the samples are evenly spaced over [0, duration]: t lands on one"
    return index


# ---- tests ----

def test_free_fall_plays_pauses_resets_and_conserves_energy(page):
    arm = NumericRobot.from_robot(PLANAR)
    open_planar(page)
    start = page.evaluate("window.dhlab.state.q.slice()")
    assert start == pytest.approx(START)
    assert page.locator("#simulation .sim-mode").input_value() == "free"
    set_field(page, "#simulation .sim-duration", FALL_SECONDS)
    page.select_option("#simulation .sim-speed", "0.5")  # half speed: time to look and pause on a loaded machine
    page.click("#simulation .sim-play")
    wait_status(page, "playing")

    # the arm moves with the playback time: the page's q is the simulation's sample at that time
    seen = []
    for _ in range(4):
        page.wait_for_timeout(220)
        seen.append(simulation(page, "[s.time, window.dhlab.state.q.slice(), s.status]"))
    times = [t for t, _, _ in seen]
    assert times == sorted(times) and times[-1] > times[0] + 0.15, seen
    assert all(np.linalg.norm(np.subtract(q, start)) > 1e-3 for _, q, _ in seen[1:])
    # (software WebGL can hold the page's main thread for a second: the playback then jumps, keeping real time)
    assert len({tuple(np.round(q, 6)) for _, q, _ in seen}) >= 2

    # pause freezes time, sliders and the 3D scene, which shows the frames at the paused q
    page.click("#simulation .sim-pause")
    wait_status(page, "paused", "ended")
    frozen_t, frozen_q = simulation(page, "[s.time, window.dhlab.state.q.slice()]")
    page.wait_for_timeout(600)
    assert simulation(page, "[s.time, window.dhlab.state.q.slice()]") == [frozen_t, frozen_q]
    np.testing.assert_allclose(slider_values(page), frozen_q, atol=0.006)  # the sliders' step is 0.01 rad
    wait_for_scene(page, arm, frozen_q)
    result = simulation(page, "s.result")
    expected_q = np.array(result["q"])[int(round(frozen_t * 60))] if abs(frozen_t * 60 - round(frozen_t * 60)) < 1e-6 else None
    if expected_q is not None:  # on a sample: the page shows exactly it (a full-turn joint wrapped into its limits)
        wrapped = (expected_q + math.pi) % (2 * math.pi) - math.pi
        np.testing.assert_allclose(np.cos(frozen_q), np.cos(wrapped), atol=1e-9)

    # resume to the end: the last sample, t = duration
    if simulation(page, "s.status") == "paused":
        page.click("#simulation .sim-play")
        wait_status(page, "ended", timeout=TIMEOUT)
    assert simulation(page, "s.time") == pytest.approx(FALL_SECONDS)
    end_q = page.evaluate("window.dhlab.state.q.slice()")
    last = np.array(result["q"][-1])
    np.testing.assert_allclose(np.cos(end_q), np.cos(last), atol=1e-9)
    np.testing.assert_allclose(np.sin(end_q), np.sin(last), atol=1e-9)
    wait_for_scene(page, arm, end_q)
    page.locator("#simulation").scroll_into_view_if_needed()
    page.locator("#simulation .sim-section.sim-dynamics").screenshot(path=str(SCREENSHOTS / "simulation-free-fall.png"))

    # reset: back to the state at Play, sliders and scene too
    page.click("#simulation .sim-reset")
    wait_status(page, "reset")
    assert page.evaluate("window.dhlab.state.q.slice()") == pytest.approx(start, abs=1e-12)
    assert page.evaluate("window.dhlab.state.qd.slice()") == pytest.approx([0.0, 0.0], abs=1e-12)
    np.testing.assert_allclose(slider_values(page), start, atol=0.006)
    wait_for_scene(page, arm, start)

    # the energy plot: what is plotted is K, V and K + V of the samples (closed forms here), and K + V is flat
    t, K, V, E = (np.array(series) for series in simulation(page, "s.plotData().energy"))
    assert len(t) == 60 * FALL_SECONDS + 1 and t[0] == 0.0 and t[-1] == pytest.approx(FALL_SECONDS)
    q_samples, qd_samples = np.array(result["q"]), np.array(result["qd"])
    np.testing.assert_allclose(K, [kinetic(q, qd) for q, qd in zip(q_samples, qd_samples)], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(V, [potential(q) for q in q_samples], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(E, K + V, atol=1e-9)
    drift = np.abs(E - E[0]).max() / K.max()
    assert K.max() > 5.0  # the arm really fell
    assert drift < 1e-6, drift  # RK4 at ≈ 1 ms: docs/simulation.md measures ≤ 1.5e-8
    shown = float(page.locator("#simulation .sim-drift").get_attribute("data-relative"))
    assert shown == pytest.approx(drift, rel=1e-6)
    assert "constant" in page.locator("#simulation .sim-drift").inner_text()

    # one sample checked against scipy's integration of the textbook equations from the same start
    i = sample_index(result, 0.5)
    np.testing.assert_allclose(q_samples[i], free_fall(start, 0.5), atol=1e-4)
    np.testing.assert_allclose(np.array(simulation(page, "s.plotData().q"))[1:, i], q_samples[i], atol=0)
    assert all(w.startswith("q") for w in result["warnings"])  # joint limits left (a full swing), reported
    assert [e for e in page.errors] == []


def pd_motion(q0, target, omega, times):
    """q(t) under Spong's PD with gravity compensation, τ = K_p e − K_d q̇ + φ(q), e = q* − q, with the gains
    docs/simulation.md documents (K_p,j = d_jj(q*) ω², K_d,j = 2 d_jj(q*) ω), integrated by scipy from rest."""
    d = np.diag(inertia_matrix(target))
    kp, kd = d * omega ** 2, 2 * d * omega

    def rhs(_, x):
        q, qd = x[:2], x[2:]
        tau = kp * (np.asarray(target) - q) - kd * qd + gravity(q)
        qdd = np.linalg.solve(inertia_matrix(q), tau - coriolis_times_qd(q, qd) - gravity(q))
        return np.concatenate([qd, qdd])

    solution = solve_ivp(rhs, (0.0, max(times)), [*q0, 0.0, 0.0], method="DOP853", rtol=1e-11, atol=1e-12, t_eval=times)
    assert solution.success
    return solution.y[:2].T


def test_pd_with_gravity_compensation_follows_the_textbook_law(page):
    open_planar(page)
    page.select_option("#simulation .sim-mode", "pd")
    target = [0.8, -0.4]
    for i, value in enumerate(target):
        set_field(page, f"#simulation .sim-target-value[data-index='{i}']", value)
    set_field(page, "#simulation .sim-duration", 4)
    set_field(page, "#simulation .sim-omega", 5)
    page.click("#simulation .sim-play")
    wait_status(page, "ended", timeout=TIMEOUT)
    result = simulation(page, "s.result")
    times = [0.25, 0.5, 1.0, 2.0, 4.0]
    expected = pd_motion(START, target, 5.0, times)
    for t, q in zip(times, expected):
        np.testing.assert_allclose(result["q"][sample_index(result, t)], q, atol=1e-5)
    np.testing.assert_allclose(page.evaluate("window.dhlab.state.q.slice()"), target, atol=1e-2)  # the sliders end there
    assert page.errors == []


def test_computed_torque_reaches_its_target(page):
    open_planar(page)
    page.select_option("#simulation .sim-mode", "computed_torque")
    assert page.locator("#simulation .sim-target").is_visible()
    target = [0.8, -0.4]
    for i, value in enumerate(target):
        set_field(page, f"#simulation .sim-target-value[data-index='{i}']", value)
    set_field(page, "#simulation .sim-duration", 3)
    set_field(page, "#simulation .sim-omega", 5)
    # real time: from the first frame to the last takes the simulated 3 s of the page's clock (status changes are
    # stamped as they happen, by a MutationObserver on the panel's data-status)
    page.evaluate("""(() => { const root = document.querySelector('#simulation'); window.simulationStamps = [];
      new MutationObserver(() => window.simulationStamps.push([root.dataset.status, performance.now()]))
        .observe(root, {attributes: true, attributeFilter: ['data-status']}); })()""")
    page.click("#simulation .sim-play")
    wait_status(page, "ended", timeout=TIMEOUT)
    stamps = dict(page.evaluate("window.simulationStamps"))
    assert 2.95 <= (stamps["ended"] - stamps["playing"]) / 1000 <= 5.0, stamps
    final = page.evaluate("window.dhlab.state.q.slice()")
    np.testing.assert_allclose(final, target, atol=1e-2)
    result = simulation(page, "s.result")
    np.testing.assert_allclose(result["q"][-1], target, atol=1e-3)
    # every joint obeys ë + 2ω ė + ω² e = 0 from rest: e(t) = e0 (1 + ω t) e^(−ω t)
    omega, e0 = 5.0, np.subtract(target, START)
    for t in (0.25, 0.5, 1.0, 2.0):
        i = sample_index(result, t)
        np.testing.assert_allclose(target - np.array(result["q"][i]), e0 * (1 + omega * t) * math.exp(-omega * t), atol=1e-6)
    tau = np.array(simulation(page, "s.plotData().tau"))
    assert tau.shape == (3, len(result["t"])) and np.abs(tau[1:]).max() > 1.0  # the controller's torques are plotted
    np.testing.assert_allclose(tau[1:, -1], gravity(target), atol=1e-2)  # at rest at q*: τ holds the arm against gravity
    assert "controller does work" in page.locator("#simulation .sim-drift").inner_text()
    wait_for_scene(page, NumericRobot.from_robot(PLANAR), final)
    page.locator("#simulation").scroll_into_view_if_needed()
    page.locator("#simulation .sim-section.sim-dynamics").screenshot(path=str(SCREENSHOTS / "simulation-computed-torque.png"))
    assert page.errors == []


def test_a_target_outside_the_limits_and_a_server_timeout_are_shown(page):
    open_planar(page)
    page.select_option("#simulation .sim-mode", "pd")
    set_field(page, "#simulation .sim-target-value[data-index='0']", 5)
    page.click("#simulation .sim-play")
    wait_status(page, "failed")
    assert "target q1" in page.locator("#simulation .sim-status").inner_text()
    set_field(page, "#simulation .sim-target-value[data-index='0']", 0.5)
    page.route("**/api/simulate", lambda route: route.fulfill(status=504, content_type="application/problem+json", body=json.dumps(
        {"type": "about:blank", "title": "Gateway Timeout", "status": 504, "detail": "the simulation took longer than 20 s", "errors": []})))
    page.click("#simulation .sim-play")
    wait_status(page, "failed")
    text = page.locator("#simulation .sim-status").inner_text()
    assert "time limit" in text and "20 s" in text
    assert simulation(page, "s.result") is None and not page.locator("#simulation .sim-plots").is_visible()


def test_a_robot_without_links_says_simulation_needs_dynamics(page):
    spec = get_json(page.base_url + "/api/robots/planar-2r")
    spec.pop("links", None)
    spec["name"] = "Planar 2R, kinematics only"
    encoded = base64.urlsafe_b64encode(json.dumps(spec).encode()).decode().rstrip("=")
    open_page(page, f"#spec={encoded}&q=0.3,0.9")
    wait_for_robot(page, "Planar 2R, kinematics only", 2)
    notice = page.locator("#simulation .sim-needs-dynamics")
    notice.wait_for(timeout=TIMEOUT)
    assert "needs dynamics" in notice.inner_text()
    assert not page.locator("#simulation .sim-play").is_visible()
    page.wait_for_function("window.dhlab.simulation.plotData().sweep && window.dhlab.simulation.plotData().sweep[0].length === 200")


def test_the_joint_sweep_plots_manipulability_and_the_smallest_singular_value(page):
    open_planar(page)
    page.wait_for_function("(() => { const d = window.dhlab.simulation.plotData().sweep; return d && d[0].length === 200; })()", timeout=TIMEOUT)
    assert page.locator("#simulation .sweep-joint").input_value() == "1"  # q2, the elbow
    values, mu, sigma = (np.array(series) for series in simulation(page, "s.plotData().sweep"))
    np.testing.assert_allclose(values, np.linspace(-3.14159, 3.14159, 200), atol=1e-12)  # q2 over the file's limits
    np.testing.assert_allclose(mu, P["l1"] * P["l2"] * np.abs(np.sin(values)), atol=1e-9)
    expected_sigma = [np.linalg.svd(planar_jacobian([START[0], v]), compute_uv=False)[-1] for v in values]
    np.testing.assert_allclose(sigma, expected_sigma, atol=1e-9)
    assert page.locator("#simulation .plot-sweep canvas").count() == 1
    page.locator("#simulation .sweep").scroll_into_view_if_needed()
    page.locator("#simulation .sweep").screenshot(path=str(SCREENSHOTS / "simulation-sweep.png"))

    # another joint: q1 moves the whole arm rigidly, so μ is l1 l2 |sin q2| at the slider's q2 all along
    page.select_option("#simulation .sweep-joint", "0")
    page.wait_for_function("(() => { const d = window.dhlab.simulation.plotData().sweep; return d && d[0].length === 200 && d[0][0] < -3; })()")
    page.wait_for_timeout(200)
    values, mu, _ = (np.array(series) for series in simulation(page, "s.plotData().sweep"))
    np.testing.assert_allclose(mu, P["l1"] * P["l2"] * abs(math.sin(START[1])), atol=1e-9)

    # the sweep follows the other joints once they settle: q2 = 1.5 gives l1 l2 sin 1.5 all along
    set_joint(page, 1, 1.5)
    expected = P["l1"] * P["l2"] * math.sin(1.5)
    page.wait_for_function("(mu) => Math.abs(window.dhlab.simulation.plotData().sweep[1][0] - mu) < 1e-9", arg=expected, timeout=TIMEOUT)
    np.testing.assert_allclose(simulation(page, "s.plotData().sweep")[1], expected, atol=1e-9)
    assert page.errors == []


def test_a_sweep_singular_throughout_says_so_instead_of_plotting_round_off(page):
    """The 6R's spherical wrist at q5 = 0: z3 and z5 in line, so J has rank 5 whatever q2 is (the oracle below
    checks it on the numbers of the robot file); the page says so in words and shows no curve of round-off."""
    q = [0.1, 0.2, 0.3, 0.4, 0.0, 0.5]
    six_r = NumericDHRobot("standard", ["R"] * 6, [0.0, 0.5, 0.4, 0.0, 0.0, 0.0],
                           [math.pi / 2, 0.0, 0.0, -math.pi / 2, math.pi / 2, 0.0], [0.4, 0.0, 0.0, 0.0, 0.0, 0.1],
                           [0.0] * 6, [1.0] * 6, [[0.0] * 3] * 6, [np.eye(3).tolist()] * 6)
    for q2 in np.linspace(-3.1, 3.1, 7):
        sv = np.linalg.svd(first_principles_jacobian(six_r, [q[0], q2, *q[2:]]), compute_uv=False)
        assert sv[-1] < 1e-12 * sv[0]
    open_page(page, "#robot=articulated-6r-spherical-wrist&q=" + ",".join(map(str, q)))
    wait_for_robot(page, "Articulated 6R with spherical wrist", 6)
    note = page.locator("#simulation .sweep-singular")
    note.wait_for(state="visible", timeout=TIMEOUT)
    text = note.inner_text()
    assert "Singular along the whole sweep" in text and "q2" in text and "200 steps" in text
    assert not page.locator("#simulation .plot-sweep").is_visible()
    assert "singular all along q2" in page.locator("#simulation .sweep-status").inner_text()
    assert "dips" not in page.locator("#simulation .sweep-status").inner_text()
    _, mu, sigma = simulation(page, "s.plotData().sweep")
    assert max(mu) == 0.0 and max(sigma) == 0.0
    page.locator("#simulation .sweep").scroll_into_view_if_needed()
    page.locator("#simulation .sweep").screenshot(path=str(SCREENSHOTS / "simulation-sweep-singular.png"))

    # the wrist bent out of line: a real curve again, and no words about a singularity throughout
    set_joint(page, 4, 0.5)
    note.wait_for(state="hidden", timeout=TIMEOUT)
    page.locator("#simulation .plot-sweep").wait_for(state="visible", timeout=TIMEOUT)
    _, _, sigma = simulation(page, "s.plotData().sweep")
    assert min(sigma) >= 0.0 and max(sigma) > 1e-3
    assert page.errors == []


def test_plots_resize_with_the_panel(page):
    open_planar(page)
    set_field(page, "#simulation .sim-duration", 0.5)
    page.click("#simulation .sim-play")
    wait_status(page, "ended")
    wide = simulation(page, "s.plotWidths()")
    page.set_viewport_size({"width": 1100, "height": 900})
    page.wait_for_timeout(600)
    narrow = simulation(page, "s.plotWidths()")
    for name in ("q", "energy", "sweep"):
        assert narrow[name] != wide[name], (name, wide, narrow)
        box = page.locator(f"#simulation .plot-{name}").bounding_box()
        assert abs(box["width"] - narrow[name]) <= 2, (name, box, narrow)  # each plot fills its box


def test_the_workspace_cloud_is_drawn_in_the_3d_view(page):
    page.set_viewport_size({"width": 1440, "height": 1400})  # tall enough for the 3D view and the plots (docs/simulation.md)
    open_planar(page)
    page.locator("#viewer").wait_for()
    wait_until(lambda: scene_of(page.base_url, sid_of(page))["connected"], timeout=60)
    button = page.locator("#simulation .workspace-toggle")
    assert button.inner_text() == "Show workspace"
    button.click()
    page.wait_for_function("document.querySelector('#simulation .workspace-toggle').textContent === 'Hide workspace'", timeout=TIMEOUT)
    cloud = get_json(f"{page.base_url}/api/sessions/{sid_of(page)}/scene?points=true")["workspace"]
    assert cloud["points"] == 5000
    positions = np.array(cloud["positions"])
    r = np.linalg.norm(positions, axis=1)
    assert r.max() <= P["l1"] + P["l2"] + 1e-6, r.max()
    assert r.min() >= abs(P["l1"] - P["l2"]) - 1e-6 and np.abs(positions[:, 2]).max() < 1e-7
    assert "5,000 tool positions" in page.locator("#simulation .workspace-info").inner_text()
    assert page.locator("#simulation .workspace-legend").is_visible()
    page.evaluate("document.querySelector('.column-centre').scrollTop = 0")
    dismiss_viser_notice(page)
    page.wait_for_timeout(2500)  # software WebGL draws 5000 points
    page.locator(".viewer-frame").screenshot(path=str(SCREENSHOTS / "simulation-workspace.png"))

    # the arm falls through its workspace: pause mid-motion for the whole-page figure
    set_field(page, "#simulation .sim-duration", FALL_SECONDS)
    page.select_option("#simulation .sim-speed", "0.25")  # slow motion: the software-rendered cloud holds the main thread
    page.click("#simulation .sim-play")
    wait_status(page, "playing")
    page.wait_for_function("window.dhlab.simulation.time > 1.2", polling=20, timeout=TIMEOUT)
    page.click("#simulation .sim-pause")
    wait_status(page, "paused", "ended")
    wait_for_scene(page, NumericRobot.from_robot(PLANAR), page.evaluate("window.dhlab.state.q.slice()"))
    assert get_json(f"{page.base_url}/api/sessions/{sid_of(page)}/scene")["workspace"]["points"] == 5000  # playing keeps the cloud
    # the lower part of the 3D view (the arm and its workspace) above the whole panel, plots included
    page.evaluate("""(() => { const column = document.querySelector('.column-centre');
      column.scrollTop = document.querySelector('#simulation .sim-plots').getBoundingClientRect().bottom - column.getBoundingClientRect().bottom + column.scrollTop + 12; })()""")
    page.wait_for_timeout(2500)
    page.screenshot(path=str(SCREENSHOTS / "simulation-page.png"))
    button.click()
    page.wait_for_function("document.querySelector('#simulation .workspace-toggle').textContent === 'Show workspace'")
    assert scene_of(page.base_url, sid_of(page))["workspace"] is None

    # shown again, then another robot: the server drops the cloud and the button says so
    button.click()
    page.wait_for_function("document.querySelector('#simulation .workspace-toggle').textContent === 'Hide workspace'", timeout=TIMEOUT)
    page.select_option("#robot-picker", "scara")
    wait_for_robot(page, "SCARA", 4)
    page.wait_for_function("document.querySelector('#simulation .workspace-toggle').textContent === 'Show workspace'")
    wait_until(lambda: scene_of(page.base_url, sid_of(page))["robot"] == "SCARA", timeout=30)
    assert scene_of(page.base_url, sid_of(page))["workspace"] is None
    assert page.errors == []
