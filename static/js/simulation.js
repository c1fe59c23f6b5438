// The simulation and plots panel under the 3D view: forward dynamics from the current state (free fall τ = 0, PD
// with gravity compensation, computed torque) played back in real time through the page's sliders, q(t), τ(t)
// and energy plots with the playback time; then the joint sweep (sweep.js) and the reachable workspace
// (workspace.js), each a section of its own. See docs/simulation.md.

import {locatedErrors, postJSON, problemOf} from "./api.js";
import {h, variableLabel} from "./dom.js";
import {formatBrief, formatNumber, parseNumber} from "./format.js";
import {JOINT_COLORS, createPlot} from "./plot.js";
import {createSweepSection} from "./sweep.js";
import {createWorkspaceSection} from "./workspace.js";

const MODES = [
  ["free", "Free fall (τ = 0)"],
  ["pd", "PD + gravity compensation"],
  ["computed_torque", "Computed torque"],
];
const SPEEDS = [["1", "real time"], ["0.5", "½ speed"], ["0.25", "¼ speed"]];
const SAMPLE_RATE = 60;        // samples a second asked of /api/simulate (the display rate)
const TICK_MS = 1000 / 60;     // a timer, not requestAnimationFrame: frames slow down while the 3D view renders in software
const MAX_DURATION = 10;
const FULL_TURN = 2 * Math.PI;

export function createSimulationPanel(root, page) {
  const controls = {};
  let robot = null;          // the accepted robot the panel is built for
  let result = null;         // the last /api/simulate answer
  let request = null;        // what produced it: {robot, q, qd, mode, target, duration, omega_n}
  let start = null;          // {q, qd} at Play: Reset returns here
  let status = "idle";       // idle | running (request) | playing | paused | ended | failed
  let time = 0;              // playback time, s
  let speed = 1;
  let playedFrom = 0;        // performance.now() − time / speed while playing
  let timer = null;
  let lastSet = null;        // q as the page holds it after our last setJointValues (a hand move pauses)
  let controller = null;     // aborts a running request when the robot changes
  let stale = false;         // the settings changed since the result: Play simulates anew

  // ---- the DOM ----
  const summary = h("summary", {class: "sim-summary"}, h("span", {class: "sim-summary-title"}, "Simulation and plots"),
    h("span", {class: "panel-hint"}, "forward dynamics from the current state · joint sweep · workspace"));
  controls.mode = h("select", {class: "sim-mode", "aria-label": "Controller"},
    MODES.map(([value, label]) => h("option", {value}, label)));
  controls.duration = h("input", {type: "number", class: "sim-duration number-box", min: 0.1, max: MAX_DURATION, step: 0.5, value: 3,
    "aria-label": "Duration in seconds"});
  controls.omega = h("input", {type: "number", class: "sim-omega number-box", min: 0.5, max: 50, step: 0.5, value: 5,
    "aria-label": "Natural frequency ω_n in rad/s"});
  controls.speed = h("select", {class: "sim-speed", "aria-label": "Playback speed"},
    SPEEDS.map(([value, label]) => h("option", {value}, label)));
  controls.play = h("button", {type: "button", class: "button sim-play", title: "Simulate from the current state and play it"}, "▶ Play");
  controls.pause = h("button", {type: "button", class: "button sim-pause", disabled: true}, "❚❚ Pause");
  controls.reset = h("button", {type: "button", class: "button sim-reset", disabled: true, title: "Back to the state at Play"}, "↺ Reset");
  controls.clock = h("span", {class: "sim-clock", role: "timer", "aria-live": "off"}, "t = 0.00 s");
  controls.targetRow = h("div", {class: "sim-target"});
  controls.omegaField = h("label", {class: "sim-field"}, h("span", {}, "ω", h("sub", {}, "n")), controls.omega, h("span", {class: "unit"}, "rad/s"));
  controls.status = h("div", {class: "sim-status", role: "status", "aria-live": "polite"});
  controls.warnings = h("div", {class: "sim-warnings", role: "note", hidden: true});
  controls.needsDynamics = h("p", {class: "sim-needs-dynamics", hidden: true},
    "Simulation needs dynamics: this robot has no links (masses, centres of mass and inertias). Add them in the DH table's "
    + "inertial section to simulate it; the sweep and the workspace below work without them.");
  const qPlotBox = h("div", {class: "plot plot-q"});
  const tauPlotBox = h("div", {class: "plot plot-tau"});
  const energyPlotBox = h("div", {class: "plot plot-energy"});
  controls.drift = h("p", {class: "sim-drift"});
  const simPlots = h("div", {class: "sim-plots", hidden: true},
    h("figure", {class: "plot-figure"}, qPlotBox),
    h("figure", {class: "plot-figure"}, tauPlotBox),
    h("figure", {class: "plot-figure"}, energyPlotBox, controls.drift));
  const simulationSection = h("section", {class: "sim-section sim-dynamics", "aria-label": "Simulation"},
    h("div", {class: "sim-controls"},
      h("label", {class: "sim-field"}, "Mode", controls.mode),
      h("label", {class: "sim-field"}, "Duration", controls.duration, h("span", {class: "unit"}, "s")),
      controls.omegaField,
      h("label", {class: "sim-field"}, "Playback", controls.speed),
      h("span", {class: "sim-buttons"}, controls.play, controls.pause, controls.reset),
      controls.clock),
    controls.targetRow,
    controls.status,
    controls.warnings,
    simPlots);

  const sweep = createSweepSection(page, {isPlaying: () => status === "playing", problemText});
  const workspace = createWorkspaceSection(page);

  const details = h("details", {class: "sim-details", open: true}, summary,
    h("div", {class: "sim-body"}, controls.needsDynamics, simulationSection, sweep.element, workspace.element));
  root.replaceChildren(details);

  const energyPlot = createPlot(energyPlotBox, {title: "Energy", xLabel: "t (s)", axes: [{label: "energy (J)"}], series: [
    {label: "kinetic K", stroke: "#d9480f"}, {label: "potential V", stroke: "#2f9e44"}, {label: "total K + V", stroke: "#1b2330", width: 2.5}]});
  const plots = {q: null, tau: null, energy: energyPlot};  // q and τ have one line per joint: built per robot

  // ---- robot ----
  page.on("accepted", (accepted) => {
    stop();
    controller?.abort();
    robot = accepted;
    result = request = start = null;
    time = 0;
    setStatus("idle");
    simPlots.hidden = true;
    controls.warnings.hidden = true;
    controls.needsDynamics.hidden = accepted.has_dynamics;
    simulationSection.hidden = !accepted.has_dynamics;
    buildTarget(accepted);
    buildJointPlots(accepted);
    sweep.build(accepted);
    workspace.robotChanged(accepted);
  });

  function buildTarget(accepted) {
    const home = accepted.home ?? accepted.joints.map(() => 0);
    controls.target = accepted.joints.map((joint, i) => h("input", {
      type: "number", class: "number-box sim-target-value", step: joint.type === "P" ? 0.01 : 0.05,
      min: joint.limits[0], max: joint.limits[1], value: roundTo(home[i], 4), "aria-label": `target ${joint.name}`,
      dataset: {index: i},
    }));
    controls.targetRow.replaceChildren(
      h("span", {class: "sim-target-label"}, "Target q*"),
      ...accepted.joints.map((joint, i) => h("label", {class: "sim-target-joint"}, h("span", {}, variableLabel(joint.name)), controls.target[i])),
      h("button", {type: "button", class: "button button-small sim-target-sliders", onclick: () => setTarget(page.state.q)}, "= sliders"),
      h("button", {type: "button", class: "button button-small sim-target-home", onclick: () => setTarget(home)}, "= home"),
    );
    showModeFields();
  }

  function setTarget(values) {
    controls.target?.forEach((box, i) => { box.value = roundTo(values[i] ?? 0, 4); });
  }

  function buildJointPlots(accepted) {
    const joints = accepted.joints.map((joint, i) => ({label: joint.name, stroke: JOINT_COLORS[i % JOINT_COLORS.length]}));
    plots.q?.destroy();
    plots.tau?.destroy();
    plots.q = createPlot(qPlotBox, {title: "Joint values q(t)", xLabel: "t (s)", series: joints, axes: [{label: unitsLabel(accepted, "q")}]});
    plots.tau = createPlot(tauPlotBox, {title: "Joint torques τ(t)", xLabel: "t (s)", series: joints.map((s) => ({...s, label: `τ${s.label.replace(/^\D+/, "")}`})),
      axes: [{label: unitsLabel(accepted, "tau")}]});
  }

  // ---- simulation ----
  function readRequest() {
    const problems = [];
    const mode = controls.mode.value;
    const duration = parseNumber(controls.duration.value);
    if (duration === null || duration <= 0 || duration > MAX_DURATION) problems.push(`the duration must be more than 0 and at most ${MAX_DURATION} s`);
    const omega = parseNumber(controls.omega.value);
    const body = {robot: page.robotPayload(), q: page.state.q.slice(), qd: page.state.qd.slice(), mode, duration, sample_rate: SAMPLE_RATE};
    if (mode !== "free") {
      if (omega === null || omega <= 0 || omega > 50) problems.push("ω_n must be more than 0 and at most 50 rad/s");
      body.omega_n = omega;
      body.target = controls.target.map((box, i) => {
        const value = parseNumber(box.value);
        const [low, high] = robot.joints[i].limits;
        if (value === null || value < low || value > high) problems.push(`target ${robot.joints[i].name} must be a number within [${formatBrief(low)}, ${formatBrief(high)}]`);
        return value;
      });
    }
    return {body, problems};
  }

  async function play() {
    if (!robot?.has_dynamics || status === "running") return;
    if (resumable()) {
      resume();
      return;
    }
    const {body, problems} = readRequest();
    if (!body.robot) problems.push("the robot is still loading");
    if (problems.length) {
      setStatus("failed", problems.join("; "));
      return;
    }
    stop();
    start = {q: body.q.slice(), qd: body.qd.slice()};
    controller?.abort();
    const job = controller = new AbortController();
    setStatus("running", body.mode === "free" ? "Simulating the fall…" : "Simulating the controller…");
    try {
      const answer = await postJSON("/api/simulate", body, {
        signal: job.signal,
        onRetry: (seconds) => setStatus("running", `The server is busy; trying again in ${seconds} s…`),
      });
      if (job !== controller) return;
      result = answer;
      request = body;
      stale = false;
      showResult();
      time = 0;
      resume();
    } catch (error) {
      if (error.name === "AbortError" || job !== controller) return;
      setStatus("failed", problemText(error));
    }
  }

  function resume() {
    speed = Number(controls.speed.value) || 1;
    if (time >= duration()) time = 0;
    playedFrom = performance.now() - (time / speed) * 1000;
    setStatus("playing");
    show(time);
    clearInterval(timer);
    timer = setInterval(tick, TICK_MS);
  }

  function tick() {
    if (!untouched()) {  // a slider, the gizmo or a room moved the arm: the simulation lets go
      pause("paused: the arm was moved by hand");
      return;
    }
    time = Math.min(duration(), ((performance.now() - playedFrom) / 1000) * speed);
    show(time);
    if (time >= duration()) {
      stop();
      setStatus("ended");
    }
  }

  function pause(note) {
    if (status !== "playing") return;
    stop();
    setStatus("paused", note);
  }

  function reset() {
    if (!start) return;
    stop();
    controller?.abort();
    time = 0;
    page.setJointValues({q: start.q, qd: start.qd});
    lastSet = page.state.q.slice();
    markPlots(0);
    setStatus(result ? "reset" : "idle");
  }

  function stop() {
    clearInterval(timer);
    timer = null;
  }

  function duration() {
    return result ? result.t[result.t.length - 1] : 0;
  }

  /** Joint values at time t, linearly between the samples (evenly spaced over [0, duration]). */
  function sampleAt(t) {
    const last = result.t.length - 1;
    const position = Math.min(last, Math.max(0, (t / duration()) * last));
    const i = Math.min(last - 1, Math.floor(position));
    const w = last === 0 ? 0 : position - i;
    const mix = (rows) => rows[i].map((value, k) => value + w * ((rows[i + 1] ?? rows[i])[k] - value));
    return last === 0 ? {q: result.q[0], qd: result.qd[0]} : {q: mix(result.q), qd: mix(result.qd)};
  }

  function show(t) {
    const {q, qd} = sampleAt(t);
    page.setJointValues({q: q.map((value, i) => shown(value, robot.joints[i])), qd});
    lastSet = page.state.q.slice();
    markPlots(t);
  }

  function markPlots(t) {
    controls.clock.textContent = `t = ${t.toFixed(2)} s${result ? ` / ${duration().toFixed(2)} s` : ""}`;
    for (const plot of [plots.q, plots.tau, plots.energy]) plot?.setMarker(result ? t : null);
  }

  /** Play goes on with the motion shown (paused or reset, same settings, the arm where the playback left it). */
  function resumable() {
    return (status === "paused" || status === "reset") && result !== null && !stale && untouched();
  }

  /** True while the page still shows what the playback last set (nobody moved the arm since). */
  function untouched() {
    if (!lastSet) return true;
    return page.state.q.length === lastSet.length && page.state.q.every((value, i) => Math.abs(value - lastSet[i]) < 1e-9);
  }

  function showResult() {
    const t = result.t;
    const columns = (rows) => rows[0].map((_, k) => rows.map((row) => row[k]));
    plots.q.setData([t, ...columns(result.q)]);
    plots.tau.setData([t, ...columns(result.tau)]);
    plots.energy.setData([t, result.energy.kinetic, result.energy.potential, result.energy.total]);
    simPlots.hidden = false;
    const drift = energyDrift(result);
    controls.drift.textContent = result.mode === "free"
      ? `τ = 0, no friction: K + V should stay constant. Largest drift ${drift.text}.`
      : `τ ≠ 0: the controller does work on the arm, so K + V changes (by up to ${formatNumber(drift.absolute)} J).`;
    controls.drift.dataset.relative = String(drift.relative);
    showWarnings(result.warnings ?? []);
  }

  /** The simulation's warnings; more than two fold into one line (a 6-axis fall leaves most joint limits). */
  function showWarnings(warnings) {
    const list = h("ul", {}, warnings.map((text) => h("li", {}, text)));
    const limits = warnings.every((text) => text.includes("outside its limits"));
    const title = limits ? `${warnings.length} joints leave their limits (joint limits are not enforced in the simulation)`
      : `${warnings.length} warnings`;
    controls.warnings.replaceChildren(warnings.length > 2 ? h("details", {}, h("summary", {}, title), list) : list);
    controls.warnings.hidden = warnings.length === 0;
  }

  function showModeFields() {
    const controlled = controls.mode.value !== "free";
    controls.targetRow.hidden = !controlled;
    controls.omegaField.hidden = !controlled;
  }

  function setStatus(next, text = "") {
    status = next;
    root.dataset.status = next;
    const playing = next === "playing";
    controls.play.disabled = next === "running" || playing || !robot?.has_dynamics;
    controls.pause.disabled = !playing;
    controls.reset.disabled = !start || next === "running";
    labelPlay();
    const described = {
      idle: "Press Play to simulate from the current joint values and velocities.",
      running: text,
      playing: result ? computedText(result) : "",
      paused: text || "Paused.",
      reset: "Back at the state of Play.",
      ended: result ? `Done: ${computedText(result)}` : "",
      failed: text,
    }[next];
    controls.status.textContent = described ?? "";
    controls.status.classList.toggle("sim-error", next === "failed");
    controls.status.classList.toggle("busy", next === "running");
  }

  function labelPlay() {
    const resuming = resumable();
    controls.play.textContent = resuming ? "▶ Resume" : "▶ Play";
    controls.play.title = resuming ? "Go on with this motion" : "Simulate from the current state and play it";
  }

  function computedText(answer) {
    const steps = `${answer.steps.toLocaleString("en")} RK4 steps of ${formatBrief(answer.dt * 1000)} ms`;
    const path = answer.path === "generated" ? "code generated from the derivation"
      : "the direct algorithms (the generated code is still being derived)";
    return `${formatBrief(duration())} s simulated in ${formatBrief(answer.compute_seconds)} s, ${steps}, by ${path}.`;
  }

  controls.play.addEventListener("click", play);
  controls.pause.addEventListener("click", () => pause());
  controls.reset.addEventListener("click", reset);
  controls.mode.addEventListener("change", () => {
    showModeFields();
    invalidate();
  });
  for (const input of [controls.duration, controls.omega]) input.addEventListener("change", invalidate);
  controls.targetRow.addEventListener("change", invalidate);
  controls.speed.addEventListener("change", () => {
    if (status === "playing") resume();
  });

  /** New settings: the next Play simulates again rather than going on with the motion shown. */
  function invalidate() {
    stale = true;
    labelPlay();
  }

  page.on("numbers", () => {
    if (status === "paused" || status === "reset") labelPlay();  // a hand move turns Resume back into Play
  });

  // ---- for tests and the curious ----
  return {
    get status() { return status; },
    get time() { return time; },
    get result() { return result; },
    get start() { return start; },
    get request() { return request; },
    plotData: () => ({q: plots.q?.data, tau: plots.tau?.data, energy: plots.energy.data, sweep: sweep.data}),
    plotWidths: () => ({q: plots.q?.width, tau: plots.tau?.width, energy: plots.energy.width, sweep: sweep.width}),
    play,
    pause: () => pause(),
    reset,
  };
}

/** Largest |E(t) − E(0)| of the total energy, relative to the peak kinetic energy (as in docs/simulation.md). */
export function energyDrift(answer) {
  const total = answer.energy.total;
  const largest = Math.max(...total.map((value) => Math.abs(value - total[0])));
  const peak = Math.max(...answer.energy.kinetic);
  if (!(peak > 0)) return {absolute: largest, relative: null, text: `${formatNumber(largest)} J`};
  const relative = largest / peak;
  return {absolute: largest, relative, text: `${formatNumber(largest)} J = ${relative.toExponential(1)} of the peak kinetic energy`};
}

/** A revolute joint whose limits span a full turn shows q wrapped into them (the same pose); else the page clamps. */
function shown(value, joint) {
  const [low, high] = joint.limits;
  if (joint.type !== "R" || high - low < FULL_TURN - 1e-3 || (value >= low && value <= high)) return value;
  const wrapped = low + ((((value - low) % FULL_TURN) + FULL_TURN) % FULL_TURN);
  return Math.min(high, wrapped);
}

function unitsLabel(accepted, kind) {
  const types = new Set(accepted.joints.map((joint) => joint.type));
  if (kind === "q") return types.size > 1 ? "q (rad, m)" : types.has("P") ? "q (m)" : "q (rad)";
  return types.size > 1 ? "τ (N·m, N)" : types.has("P") ? "f (N)" : "τ (N·m)";
}

function roundTo(value, decimals) {
  return Number(Number(value).toFixed(decimals));
}

function problemText(error) {
  const problem = problemOf(error);
  const lead = {
    0: "The server cannot be reached.",
    503: "The server is busy (too many derivations and simulations waiting); try again in a moment.",
    504: "The simulation took longer than the server's time limit; try a shorter duration or a larger step.",
    422: "The simulation cannot be run:",
  }[problem.status] ?? `The request failed (${problem.status}).`;
  const located = locatedErrors(problem);
  const detail = located.length ? located.join("; ") : problem.detail ?? "";
  return problem.status === 503 || problem.status === 0 ? lead : `${lead} ${detail}`.trim();
}
