// The five-bar's controls in the drive-train lab (lab.js): sliders for m3, lc3, m4, lc4, the balance condition
// m3·lc3·l2 = m4·lc4·l1 with both products, a Decouple button that solves it for one parameter, d12 and every c_ijk
// at q with a verdict, and "Show in 3D". The lab owns the parameters (``params``) and the evaluations.

import {h} from "./dom.js";
import {formatNumber} from "./format.js";
import {renderInline} from "./math.js";

// the sliders of the five-bar, and the order in which Decouple tries to solve the condition for one of them
const KNOBS = [
  {name: "m3", label: ["m", 3], unit: "kg", range: () => [0.1, 5], step: 0.01, what: "mass of link 3"},
  {name: "lc3", label: ["l", "c3"], unit: "m", range: (p) => [0, p.l3], step: 0.001, what: "centre of mass of link 3, along it"},
  {name: "m4", label: ["m", 4], unit: "kg", range: () => [0.1, 5], step: 0.01, what: "mass of link 4"},
  {name: "lc4", label: ["l", "c4"], unit: "m", range: (p) => [0, 2 * p.l4], step: 0.001, what: "centre of mass of link 4, behind its joint"},
];
const SOLVE_ORDER = ["lc4", "lc3", "m4", "m3"];
/** The parameters the sliders set. */
export const FIVE_BAR_KNOBS = KNOBS.map(({name}) => name);

/**
 * The controls, drawn in ``root`` over the lab's ``params`` (changed in place). ``changed()`` after a slider moves
 * or Decouple sets one, ``settled()`` when a slider is let go (or after Decouple), ``show()`` for "Show in 3D".
 * Returns {build(), parameters(), showNumbers(answer) → decoupled, showState(shownInMain)}.
 */
export function createFiveBarControls(root, params, {changed, settled, show}) {
  const knobParts = new Map();
  const condition = h("p", {class: "lab-condition"});
  const verdict = h("p", {class: "lab-verdict", role: "status", "aria-live": "polite"});
  const fiveNumbers = h("div", {class: "lab-five-numbers"});
  const solveNote = h("p", {class: "lab-small lab-solve-note", role: "status", "aria-live": "polite"});
  const showNote = h("p", {class: "lab-small lab-show-note"});
  const decoupleButton = h("button", {type: "button", class: "button lab-decouple", onclick: decouple,
    title: "Solve m3·lc3·l2 = m4·lc4·l1 for one parameter"}, "Decouple");
  const showButton = h("button", {type: "button", class: "button lab-show", onclick: show,
    title: "Load this five-bar, with these parameters, in the main view: its sliders animate the parallelogram"}, "Show in 3D");

  function buildControls() {
    const sliders = h("div", {class: "lab-knobs"});
    for (const knob of KNOBS) {
      const [low, high] = knob.range(params);
      const input = h("input", {type: "range", class: "slider", min: String(low), max: String(high), step: String(knob.step),
        value: String(params[knob.name]), id: `lab-${knob.name}`, "aria-label": `${knob.name}, ${knob.what}`,
        // numbers follow every move; the main view's robot (a new spec: a new derivation) when the slider is let go
        oninput: () => { params[knob.name] = Number(input.value); knobChanged(); },
        onchange: () => settled()});
      const readout = h("output", {class: "lab-readout", for: `lab-${knob.name}`, dataset: {knob: knob.name}});
      knobParts.set(knob.name, {input, readout});
      sliders.append(h("label", {class: "lab-knob", title: knob.what}, h("span", {class: "lab-knob-name"}, knob.label[0], h("sub", {}, String(knob.label[1]))), input, readout));
    }
    root.replaceChildren(
      h("h3", {}, "Five-bar: balance the linkage"),
      h("p", {class: "lab-small"}, math("d_{12} = (m_3 l_{c3} l_2 - m_4 l_{c4} l_1)\\cos(q_2 - q_1)"), ": when ",
        math("m_3 l_{c3} l_2 = m_4 l_{c4} l_1"), ", D is diagonal and constant, every ", math("c_{ijk}"), " vanishes and ",
        math("\\tau_1, \\tau_2"), " each involve one joint only."),
      sliders, condition,
      h("div", {class: "lab-actions"}, decoupleButton, showButton, verdict),
      solveNote, fiveNumbers, showNote);
    renderKnobs();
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
    changed();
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
      changed();
      settled();
      return;
    }
    solveNote.dataset.changed = "";
    solveNote.textContent = "No single parameter within its slider's range satisfies m3·lc3·l2 = m4·lc4·l1; move one closer first.";
  }

  function solveFormula(name) {
    return {lc4: "m3·lc3·l2 / (m4·l1)", lc3: "m4·lc4·l1 / (m3·l2)", m4: "m3·lc3·l2 / (lc4·l1)", m3: "m4·lc4·l1 / (lc3·l2)"}[name];
  }

  /** d12 and every c_ijk of the five-bar at q, and the verdict; true when they all vanish (decoupled). */
  function renderFiveBarNumbers(answer) {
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
    return decoupled;
  }

  function renderShowState(shownInMain) {
    showButton.setAttribute("aria-pressed", String(shownInMain));
    showNote.textContent = shownInMain
      ? "The main view shows this five-bar with these parameters: its joint sliders animate the parallelogram, and the sliders here update its numbers."
      : "";
  }

  return {
    build: buildControls,
    parameters: knobParameters,
    showNumbers: renderFiveBarNumbers,
    showState: renderShowState,
  };
}

function math(latex) {
  const span = h("span", {class: "lab-inline-math"});
  renderInline(latex, span);
  return span;
}
