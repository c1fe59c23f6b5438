// The drive-train lab (textbook problem 7): the planar 2R's three drives side by side — direct, remotely driven,
// five-bar parallelogram — with their tables, D(q), the nonzero Christoffel symbols and τ, the coupling terms
// highlighted, and D at the page's q. For the five-bar, sliders for m3, lc3, m4, lc4 with d12 and every c_ijk at
// q (POST /api/evaluate with parameters and christoffel: true), a Decouple button that solves
// m3·lc3·l2 = m4·lc4·l1 for one of them, a verdict, and "Show in 3D" to put that five-bar in the main view.

import {getJSON, postJSON} from "./api.js";
import {h} from "./dom.js";
import {formatNumber} from "./format.js";
import {bodiesList, dhTable, driveTerms, numericChristoffel, numericD} from "./lab-drive.js";
import {renderInline} from "./math.js";

const FIVE_BAR = "five-bar-parallelogram";
const DRIVES = [
  {id: "planar-2r", key: "direct", title: "Direct drive",
    note: "a motor at each joint; q2 is the angle of link 2 relative to link 1."},
  {id: "planar-2r-remote", key: "remote", title: "Remotely driven",
    note: "both motors at the base, a belt turns link 2; q2 is its absolute angle, so θ2 = q2 − q1."},
  {id: FIVE_BAR, key: "five-bar", title: "Five-bar parallelogram",
    note: "a closed chain, both motors at the base; q1, q2 are the absolute angles of links 1 and 2."},
];
// the sliders of the five-bar, and the order in which Decouple tries to solve the condition for one of them
const KNOBS = [
  {name: "m3", label: ["m", 3], unit: "kg", range: () => [0.1, 5], step: 0.01, what: "mass of link 3"},
  {name: "lc3", label: ["l", "c3"], unit: "m", range: (p) => [0, p.l3], step: 0.001, what: "centre of mass of link 3, along it"},
  {name: "m4", label: ["m", 4], unit: "kg", range: () => [0.1, 5], step: 0.01, what: "mass of link 4"},
  {name: "lc4", label: ["l", "c4"], unit: "m", range: (p) => [0, 2 * p.l4], step: 0.001, what: "centre of mass of link 4, behind its joint"},
];
const SOLVE_ORDER = ["lc4", "lc3", "m4", "m3"];
const FALLBACK_Q = [0.5, 1.2];  // when the main view's robot is not a 2-joint arm, or sits where q1 = q2 (below)
// the five-bar's c_ijk go with sin(q2 − q1): at q1 = q2 (or q2 − q1 = ±π) they all read 0 by coincidence, hiding the
// coupling the lab is about; a main view found there when the lab opens is not followed until its q moves
const COINCIDENCE = 1e-6;
const PUSH_DELAY_MS = 250;

export function createLabView(root, page) {
  let started = false;
  const drives = new Map();  // key → {drive, spec, dynamics, column parts, numbers}
  const params = {};         // the five-bar's parameters as the lab sets them
  let baseSpec = null;       // the built-in five-bar spec
  let shownInMain = false;   // "Show in 3D" put the lab's five-bar in the main view
  let pushTimer = null;
  let coincidentQ = null;    // the main view's q (q1 = q2) the lab opened at, and shows FALLBACK_Q instead of
  const evaluator = latestOnly(evaluateAll);

  const status = h("p", {class: "lab-status", role: "status", "aria-live": "polite"}, "Open the tab to load the three drives.");
  const qLine = h("p", {class: "lab-q"});
  const grid = h("div", {class: "lab-grid"});
  const controls = h("section", {class: "lab-controls", "aria-label": "Five-bar: balance the linkage"});
  root.replaceChildren(
    h("div", {class: "panel-head"}, h("h2", {}, "Drive-train lab"), h("span", {class: "panel-hint"}, "one planar 2R, three ways to drive it")),
    h("p", {class: "lab-intro"}, "Coupling terms — the off-diagonal entries of D, the Christoffel symbols c", h("sub", {}, "ijk"),
      " and the terms of τ that mix the joints — are ", h("span", {class: "lab-coupling"}, "highlighted"), "."),
    status, controls, qLine, grid);

  // numbers only while the tab is shown (each round is three evaluations); catching up when it is shown again
  const visible = () => started && !root.hidden;
  page.on("tab", (name) => {
    if (name !== "lab") return;
    if (!started) start();
    else evaluator();
  });
  page.on("numbers", () => { if (visible()) evaluator(); });
  page.on("accepted", (robot) => {
    // the student picked another robot: the main view no longer shows the lab's five-bar
    if (shownInMain && robot.name !== baseSpec?.name) shownInMain = false;
    renderShowState();
    if (visible()) evaluator();
  });

  async function start() {
    started = true;
    status.textContent = "Loading the three drives…";
    try {
      const specs = await Promise.all(DRIVES.map((d) => getJSON(`/api/robots/${encodeURIComponent(d.id)}`)));
      DRIVES.forEach((drive, i) => drives.set(drive.key, {drive, spec: specs[i]}));
    } catch (error) {
      started = false;
      status.textContent = `The drives could not be loaded: ${error.message}`;
      return;
    }
    baseSpec = drives.get("five-bar").spec;
    Object.assign(params, baseSpec.parameters);
    const current = page.state.spec;
    if (current?.name === baseSpec.name) {  // the main view already shows a five-bar: start from its values
      for (const {name} of KNOBS) if (Number.isFinite(current.parameters?.[name])) params[name] = current.parameters[name];
    }
    const opening = page.state.q;
    if (page.robot()?.dof === 2 && opening?.length === 2 && Math.abs(Math.sin(opening[1] - opening[0])) < COINCIDENCE) {
      coincidentQ = opening.slice();
    }
    buildControls();
    for (const entry of drives.values()) buildColumn(entry);
    status.textContent = "Deriving the dynamics…";
    evaluator();
    const results = await Promise.allSettled([...drives.values()].map(deriveInto));
    const failed = results.filter((r) => r.status === "rejected").length;
    status.textContent = failed ? `${failed} of the derivations failed (see the columns).` : "";
    status.hidden = !failed;
  }

  // ---- the three columns ----

  function buildColumn(entry) {
    const {drive, spec} = entry;
    const parts = {
      symbolic: h("div", {class: "lab-symbolic"}, h("p", {class: "placeholder"}, "deriving D(q), c_ijk and τ…")),
      numeric: h("div", {class: "lab-numeric"}),
    };
    entry.parts = parts;
    const column = h("article", {class: "lab-drive", dataset: {drive: drive.key}},
      h("h3", {}, drive.title),
      h("p", {class: "lab-note"}, drive.note),
      h("h4", {}, spec.bodies?.length ? "Serial joints (DH)" : "DH table"),
      dhTable(spec),
      spec.bodies?.length ? [h("h4", {}, "Extra bodies (closing links)"), bodiesList(spec)] : null,
      parts.symbolic,
      h("h4", {}, "D at q"),
      parts.numeric);
    entry.column = column;
    grid.append(column);
  }

  async function deriveInto(entry) {
    try {
      entry.dynamics = await postJSON("/api/dynamics", {robot: entry.drive.id}, {
        onRetry: (s) => { entry.parts.symbolic.replaceChildren(h("p", {class: "placeholder"}, `server busy, retrying in ${s} s…`)); },
      });
    } catch (error) {
      entry.parts.symbolic.replaceChildren(h("p", {class: "lab-error"}, `The dynamics could not be derived: ${error.message}`));
      throw error;
    }
    entry.parts.symbolic.replaceChildren(...driveTerms(entry.dynamics, entry.spec));
    if (entry.numbers) entry.parts.numeric.replaceChildren(numericD(entry.numbers.D), numericChristoffel(entry.numbers.christoffel, entry.dynamics));
    renderVanished();
  }

  // ---- numbers at q ----

  function labQ() {
    const robot = page.robot();
    const q = page.state.q;
    const twoJoints = robot?.dof === 2 && Array.isArray(q) && q.length === 2 && q.every(Number.isFinite);
    if (twoJoints && coincidentQ && q.every((value, i) => value === coincidentQ[i])) {
      return {q: FALLBACK_Q.slice(), fromPage: false, coincident: q.slice()};
    }
    coincidentQ = null;  // the main view's q moved (or its robot changed): from now on the lab follows it
    if (twoJoints) return {q: q.slice(), fromPage: true};
    return {q: FALLBACK_Q.slice(), fromPage: false};
  }

  async function evaluateAll() {
    if (!drives.size) return;
    const {q, fromPage, coincident} = labQ();
    const requests = [...drives.values()].map(async (entry) => {
      const body = {robot: entry.drive.id, q, christoffel: true};
      if (entry.drive.key === "five-bar") body.parameters = knobParameters();
      try {
        return {entry, answer: await postJSON("/api/evaluate", body)};
      } catch (error) {
        return {entry, error};
      }
    });
    const results = await Promise.all(requests);
    qLine.replaceChildren(...qText(q, fromPage, coincident));
    for (const {entry, answer, error} of results) {
      if (error) {
        entry.parts.numeric.replaceChildren(h("p", {class: "lab-error"}, error.message));
        continue;
      }
      entry.numbers = answer;
      entry.parts.numeric.replaceChildren(numericD(answer.D), numericChristoffel(answer.christoffel, entry.dynamics));
    }
    renderFiveBarNumbers();
  }

  function qText(q, fromPage, coincident) {
    const values = `q = (${q.map((v) => formatNumber(v)).join(", ")}) rad`;
    if (coincident) {
      return ["Numbers at ", h("strong", {}, values), `, not at the main view's q = (${coincident.map((v) => formatNumber(v)).join(", ")}):`
        + " where q1 = q2 every c", h("sub", {}, "ijk"), " of the five-bar is 0 by coincidence (they go with sin(q2 − q1)),"
        + " which would hide its coupling. Move the main view's sliders and the numbers follow them."];
    }
    return fromPage
      ? ["Numbers at the main view's ", h("strong", {}, values), " (its sliders move them; q2 is relative in the direct drive, absolute in the other two)."]
      : ["The main view's robot is not a 2-joint arm: numbers at ", h("strong", {}, values), "."];
  }

  // ---- the five-bar's controls ----

  const knobParts = new Map();
  const condition = h("p", {class: "lab-condition"});
  const verdict = h("p", {class: "lab-verdict", role: "status", "aria-live": "polite"});
  const fiveNumbers = h("div", {class: "lab-five-numbers"});
  const solveNote = h("p", {class: "lab-small lab-solve-note", role: "status", "aria-live": "polite"});
  const showNote = h("p", {class: "lab-small lab-show-note"});
  const decoupleButton = h("button", {type: "button", class: "button lab-decouple", onclick: decouple,
    title: "Solve m3·lc3·l2 = m4·lc4·l1 for one parameter"}, "Decouple");
  const showButton = h("button", {type: "button", class: "button lab-show", onclick: showInMain,
    title: "Load this five-bar, with these parameters, in the main view: its sliders animate the parallelogram"}, "Show in 3D");

  function buildControls() {
    const sliders = h("div", {class: "lab-knobs"});
    for (const knob of KNOBS) {
      const [low, high] = knob.range(params);
      const input = h("input", {type: "range", class: "slider", min: String(low), max: String(high), step: String(knob.step),
        value: String(params[knob.name]), id: `lab-${knob.name}`, "aria-label": `${knob.name}, ${knob.what}`,
        // numbers follow every move; the main view's robot (a new spec: a new derivation) when the slider is let go
        oninput: () => { params[knob.name] = Number(input.value); knobChanged(); },
        onchange: () => schedulePush()});
      const readout = h("output", {class: "lab-readout", for: `lab-${knob.name}`, dataset: {knob: knob.name}});
      knobParts.set(knob.name, {input, readout});
      sliders.append(h("label", {class: "lab-knob", title: knob.what}, h("span", {class: "lab-knob-name"}, knob.label[0], h("sub", {}, String(knob.label[1]))), input, readout));
    }
    controls.replaceChildren(
      h("h3", {}, "Five-bar: balance the linkage"),
      h("p", {class: "lab-small"}, math("d_{12} = (m_3 l_{c3} l_2 - m_4 l_{c4} l_1)\\cos(q_2 - q_1)"), ": when ",
        math("m_3 l_{c3} l_2 = m_4 l_{c4} l_1"), ", D is diagonal and constant, every ", math("c_{ijk}"), " vanishes and ",
        math("\\tau_1, \\tau_2"), " each involve one joint only."),
      sliders, condition,
      h("div", {class: "lab-actions"}, decoupleButton, showButton, verdict),
      solveNote, fiveNumbers, showNote);
    renderKnobs();
    renderShowState();
  }

  function renderKnobs() {
    for (const knob of KNOBS) {
      const {input, readout} = knobParts.get(knob.name);
      if (Number(input.value) !== params[knob.name]) input.value = String(params[knob.name]);
      readout.dataset.value = String(params[knob.name]);
      readout.textContent = `${formatNumber(params[knob.name])} ${knob.unit}`;
    }
    const left = params.m3 * params.lc3 * params.l2;
    const right = params.m4 * params.lc4 * params.l1;
    condition.replaceChildren(math("m_3 l_{c3} l_2 ="), " ", h("strong", {dataset: {product: "3"}}, formatNumber(left)),
      " kg m², ", math("m_4 l_{c4} l_1 ="), " ", h("strong", {dataset: {product: "4"}}, formatNumber(right)), " kg m²",
      ` (l1 = ${formatNumber(params.l1)} m, l2 = ${formatNumber(params.l2)} m)`);
  }

  function knobParameters() {
    return Object.fromEntries(KNOBS.map(({name}) => [name, params[name]]));
  }

  function knobChanged() {
    solveNote.textContent = "";
    renderKnobs();
    evaluator();
  }

  /** Solve m3·lc3·l2 = m4·lc4·l1 for the first of lc4, lc3, m4, m3 whose solution lies within its slider's range. */
  function decouple() {
    const p = params;
    const solutions = {
      lc4: p.m3 * p.lc3 * p.l2 / (p.m4 * p.l1),
      lc3: p.m4 * p.lc4 * p.l1 / (p.m3 * p.l2),
      m4: p.lc4 > 0 ? p.m3 * p.lc3 * p.l2 / (p.lc4 * p.l1) : NaN,
      m3: p.lc3 > 0 ? p.m4 * p.lc4 * p.l1 / (p.lc3 * p.l2) : NaN,
    };
    for (const name of SOLVE_ORDER) {
      const knob = KNOBS.find((k) => k.name === name);
      const [low, high] = knob.range(p);
      const value = solutions[name];
      if (!Number.isFinite(value) || value < low || value > high) continue;
      const before = p[name];
      p[name] = value;
      renderKnobs();
      solveNote.dataset.changed = name;
      solveNote.textContent = `Decouple changed ${name}: ${formatNumber(before)} → ${formatNumber(value)} ${knob.unit} (${name} = ${solveFormula(name)}).`;
      evaluator();
      schedulePush();
      return;
    }
    solveNote.dataset.changed = "";
    solveNote.textContent = "No single parameter within its slider's range satisfies m3·lc3·l2 = m4·lc4·l1; move one closer first.";
  }

  function solveFormula(name) {
    return {lc4: "m3·lc3·l2 / (m4·l1)", lc3: "m4·lc4·l1 / (m3·l2)", m4: "m3·lc3·l2 / (lc4·l1)", m3: "m4·lc4·l1 / (lc3·l2)"}[name];
  }

  function renderFiveBarNumbers() {
    const entry = drives.get("five-bar");
    const answer = entry?.numbers;
    if (!answer) return;
    const d12 = answer.D[0][1];
    const cells = [h("span", {class: "lab-num lab-coupling", dataset: {five: "d12", value: String(d12)}}, "d", h("sub", {}, "12"), ` = ${formatNumber(d12)}`)];
    for (const c of answer.christoffel) {
      cells.push(h("span", {class: "lab-num", dataset: {five: `c${c.i}${c.j}${c.k}`, value: String(c.value)}},
        "c", h("sub", {}, `${c.i}${c.j}${c.k}`), ` = ${formatNumber(c.value)}`));
    }
    fiveNumbers.replaceChildren(...cells);
    const decoupled = d12 === 0 && answer.christoffel.every((c) => c.value === 0);
    verdict.dataset.verdict = decoupled ? "decoupled" : "coupled";
    const largest = Math.max(...answer.christoffel.map((c) => Math.abs(c.value)));
    verdict.replaceChildren(...(decoupled
      ? ["decoupled: D is diagonal and constant, every c", h("sub", {}, "ijk"), " = 0"]
      : ["coupled: d", h("sub", {}, "12"), ` = ${formatNumber(d12)}, max |c`, h("sub", {}, "ijk"), `| = ${formatNumber(largest)}`]));
    entry.decoupled = decoupled;
    renderVanished();
  }

  /** In the five-bar's column the coupling terms turn green, marked "→ 0", while the parameters make them vanish. */
  function renderVanished() {
    const entry = drives.get("five-bar");
    entry?.column?.classList.toggle("lab-vanished", Boolean(entry.decoupled));
  }

  // ---- the main view ----

  function fiveBarSpec() {
    const spec = structuredClone(baseSpec);
    spec.parameters = {...spec.parameters, ...knobParameters()};
    return spec;
  }

  async function showInMain() {
    shownInMain = true;
    renderShowState();
    await pushSpec(true);
  }

  function schedulePush() {
    if (!shownInMain) return;
    clearTimeout(pushTimer);
    pushTimer = setTimeout(() => pushSpec(false), PUSH_DELAY_MS);
  }

  /**
   * The main view's q while it shows the lab's five-bar, or is loading it (no robot accepted yet: the q of the load in
   * flight is already in the page's state); null otherwise.
   */
  function mainFiveBarQ() {
    const robot = page.robot();
    const showing = robot ? robot.name === baseSpec.name && robot.dof === 2 : shownInMain;
    const q = page.state.q;
    return showing && q.length === 2 && q.every(Number.isFinite) ? q.slice() : null;
  }

  /** Load the lab's five-bar into the main view; page.load runs a load asked for during another one after it. */
  async function pushSpec(fromButton) {
    const own = mainFiveBarQ();
    const q = own ?? (fromButton ? labQ().q : undefined);
    const {qd, qdd} = page.state;
    await page.load({base: FIVE_BAR, spec: fiveBarSpec(), q, qd: own ? qd : undefined, qdd: own ? qdd : undefined});
    renderShowState();
  }

  function renderShowState() {
    if (!baseSpec) return;
    showButton.setAttribute("aria-pressed", String(shownInMain));
    showNote.textContent = shownInMain
      ? "The main view shows this five-bar with these parameters: its joint sliders animate the parallelogram, and the sliders here update its numbers."
      : "";
  }

  return {start: () => { if (!started) start(); }, parameters: () => ({...params}), get shownInMain() { return shownInMain; }};
}

// ---- helpers ----

function math(latex) {
  const span = h("span", {class: "lab-inline-math"});
  renderInline(latex, span);
  return span;
}

/** Run `task` with at most one call in flight; calls meanwhile collapse into one more run after it. */
function latestOnly(task) {
  let running = false;
  let again = false;
  return async function run() {
    if (running) {
      again = true;
      return;
    }
    running = true;
    try {
      do {
        again = false;
        await task();
      } while (again);
    } finally {
      running = false;
    }
  };
}
