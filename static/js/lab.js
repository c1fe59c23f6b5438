// The drive-train lab (textbook problem 7): the planar 2R's three drives side by side — direct, remotely driven,
// five-bar parallelogram — with their tables, D(q), the nonzero Christoffel symbols and τ, the coupling terms
// highlighted, and D at the page's q. For the five-bar, sliders for m3, lc3, m4, lc4 with d12 and every c_ijk at
// q (POST /api/evaluate with parameters and christoffel: true), a Decouple button that solves
// m3·lc3·l2 = m4·lc4·l1 for one of them, a verdict, and "Show in 3D" to put that five-bar in the main view.

import {getJSON, postJSON} from "./api.js";
import {h} from "./dom.js";
import {formatNumber} from "./format.js";
import {bodiesList, dhTable, driveTerms, numericChristoffel, numericD} from "./lab-drive.js";
import {FIVE_BAR_KNOBS, createFiveBarControls} from "./lab-five-bar.js";

const FIVE_BAR = "five-bar-parallelogram";
const DRIVES = [
  {id: "planar-2r", key: "direct", title: "Direct drive",
    note: "a motor at each joint; q2 is the angle of link 2 relative to link 1."},
  {id: "planar-2r-remote", key: "remote", title: "Remotely driven",
    note: "both motors at the base, a belt turns link 2; q2 is its absolute angle, so θ2 = q2 − q1."},
  {id: FIVE_BAR, key: "five-bar", title: "Five-bar parallelogram",
    note: "a closed chain, both motors at the base; q1, q2 are the absolute angles of links 1 and 2."},
];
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
      for (const name of FIVE_BAR_KNOBS) if (Number.isFinite(current.parameters?.[name])) params[name] = current.parameters[name];
    }
    const opening = page.state.q;
    if (page.robot()?.dof === 2 && opening?.length === 2 && Math.abs(Math.sin(opening[1] - opening[0])) < COINCIDENCE) {
      coincidentQ = opening.slice();
    }
    fiveBar.build();
    renderShowState();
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
      if (entry.drive.key === "five-bar") body.parameters = fiveBar.parameters();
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

  const fiveBar = createFiveBarControls(controls, params, {changed: () => evaluator(), settled: () => schedulePush(), show: showInMain});

  function renderFiveBarNumbers() {
    const entry = drives.get("five-bar");
    if (!entry?.numbers) return;
    entry.decoupled = fiveBar.showNumbers(entry.numbers);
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
    spec.parameters = {...spec.parameters, ...fiveBar.parameters()};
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
    if (baseSpec) fiveBar.showState(shownInMain);
  }

  return {start: () => { if (!started) start(); }, parameters: () => ({...params}), get shownInMain() { return shownInMain; }};
}

// ---- helpers ----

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
