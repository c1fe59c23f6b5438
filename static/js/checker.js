// "Check an entry": under each derivation section, a student picks a result (A_i, T_0^n, J, det J, D,
// c_ijk, V, φ, τ), clicks one of its entries and types an answer in textbook shorthand; POST /api/check
// says at once whether it is right, with the hint and, when wrong, a counterexample.

import {locatedErrors, postJSON, problemOf} from "./api.js";
import {h} from "./dom.js";
import {renderInline} from "./math.js";

/** The results of a kinematics or dynamics answer that can be checked, entry by entry: those of the parts
 *  that have arrived complete (a staged answer, docs/contract.md). */
export function checkableResults(kind, answer) {
  const arrived = (name) => (answer.parts ?? []).every((part) => part.name !== name || part.status === "complete");
  if (kind === "kinematics") {
    const n = answer.A.length;
    return [
      ...answer.A.map((A, i) => matrixResult(`A${i + 1}`, `A_{${i + 1}}`, A.rows, A.cols, (r, c) => `A${i + 1}[${r},${c}]`)),
      {...matrixResult("T", `T_0^{${n}}`, answer.T.rows, answer.T.cols, (r, c) => `T[${r},${c}]`), label: `T₀${superscript(n)} (end effector)`},
      matrixResult("J", "J", answer.jacobian.rows, answer.jacobian.cols, (r, c) => `J[${r},${c}]`),
      ...(arrived("singularity") ? [scalarResult("det", "\\det J", "det")] : []),
    ];
  }
  const n = answer.D.rows;
  const christoffel = Array.from({length: n}, (_, k) => matrixResult(
    `c${k + 1}`, `c_{ij${k + 1}}`, n, n, (i, j) => `c[${i},${j},${k + 1}]`,
    (i, j) => `c_{${i}${j}${k + 1}}`));
  return [
    matrixResult("D", "D", n, n, (r, c) => `D[${r},${c}]`),
    ...(arrived("christoffel") ? christoffel : []),
    ...(arrived("phi") ? [scalarResult("V", "V", "V"), vectorResult("phi", "\\phi", n, (k) => `phi[${k}]`)] : []),
    ...(arrived("tau") ? [vectorResult("tau", "\\tau", n, (k) => `tau[${k}]`)] : []),
  ];
}

/** What a staged answer cannot check yet or at all, in a sentence (empty when everything arrived). */
export function missingResults(kind, answer) {
  const names = {singularity: "det J", christoffel: "c_ijk", phi: "V and φ", tau: "τ"};
  const missing = (answer.parts ?? []).filter((part) => part.status !== "complete" && names[part.name]);
  if (!missing.length) return "";
  const running = missing.filter((part) => part.status === "running").map((part) => names[part.name]);
  const ended = missing.filter((part) => part.status !== "running").map((part) => names[part.name]);
  return [running.length ? `${running.join(", ")}: still being derived` : "",
    ended.length ? `${ended.join(", ")}: not derived within the server's budget, so not checkable` : ""].filter(Boolean).join("; ");
}

function matrixResult(id, latex, rows, cols, target, cellLatex = (r, c) => `${latex}_{${r}${c}}`) {
  return {id, latex, rows, cols, target, cellLatex};
}

function vectorResult(id, latex, n, target) {
  return {id, latex, rows: n, cols: 1, target: (r) => target(r), cellLatex: (r) => `${latex}_{${r}}`};
}

function scalarResult(id, latex, target) {
  return {id, latex, rows: 1, cols: 1, target: () => target, cellLatex: () => latex};
}

/** Entry labels: T_{14}, J_{21}, (A_3)_{24}, c_{121}, τ_2. */
function entryLatex(result, r, c) {
  if (result.id.startsWith("A") && result.rows > 1) return `(${result.latex})_{${r}${c}}`;
  if (result.id === "T") return `(${result.latex})_{${r}${c}}`;
  if (result.id === "J" || result.id === "D") return `${result.latex}_{${r}${c}}`;
  return result.cellLatex(r, c);
}

/** The collapsible checker of one section; the grid is built (and KaTeX run) only when it is opened. */
export function createChecker(kind, answer, robot) {
  const results = checkableResults(kind, answer);
  const select = h("select", {class: "checker-select", "aria-label": "Result to check"},
    results.map((result) => h("option", {value: result.id}, optionText(result))));
  const grid = h("div", {class: "checker-grid", role: "group", "aria-label": "Entries"});
  const targetLabel = h("span", {class: "checker-target"});
  const input = h("input", {type: "text", class: "checker-answer", autocomplete: "off", spellcheck: "false",
    placeholder: "e.g. c1*c23 - s1*s5*s6", "aria-label": "Your answer for the chosen entry", disabled: true});
  const submit = h("button", {type: "submit", class: "button button-small checker-submit", disabled: true}, "Check");
  const spinner = h("span", {class: "spinner checker-spinner", "aria-hidden": "true", hidden: true});
  const output = h("div", {class: "checker-output", role: "status", "aria-live": "polite"});
  const form = h("form", {class: "checker-form"},
    h("label", {class: "checker-label"}, targetLabel, " ="), input, submit, spinner);
  const missing = missingResults(kind, answer);
  const body = h("div", {class: "checker-body"},
    h("p", {class: "hint"}, "Pick a result and an entry, type its value in textbook shorthand (c1, s12, l1*c1 + l2*c12), then Check."),
    missing ? h("p", {class: "hint checker-missing"}, `Not available: ${missing}.`) : "",
    select, grid, form, output);
  const element = h("details", {class: "checker", dataset: {kind}},
    h("summary", {class: "checker-title"}, "Check an entry"), body);

  let target = null;
  let controller = null;
  let built = false;

  function buildGrid() {
    const result = results.find((r) => r.id === select.value) ?? results[0];
    grid.style.gridTemplateColumns = `repeat(${result.cols}, minmax(2.6rem, max-content))`;
    const cells = [];
    for (let r = 1; r <= result.rows; r += 1) {
      for (let c = 1; c <= result.cols; c += 1) {
        const label = h("span", {class: "checker-cell-math"});
        renderInline(entryLatex(result, r, c), label);
        const name = result.target(r, c);
        cells.push(h("button", {type: "button", class: "checker-cell", dataset: {target: name},
          "aria-pressed": "false", "aria-label": `entry ${name}`, onclick: () => choose(name, entryLatex(result, r, c))}, label));
      }
    }
    grid.replaceChildren(...cells);
    if (result.rows * result.cols === 1) choose(result.target(1, 1), entryLatex(result, 1, 1));
    else clearTarget();
  }

  function clearTarget() {
    target = null;
    input.value = "";
    output.replaceChildren();
    targetLabel.textContent = "choose an entry";
    input.disabled = submit.disabled = true;
  }

  function choose(name, latex) {
    // the previous entry's answer would read as part of this one's ("off by a factor of −2")
    if (name !== target) input.value = "";
    target = name;
    for (const cell of grid.querySelectorAll(".checker-cell")) {
      const on = cell.dataset.target === name;
      cell.classList.toggle("selected", on);
      cell.setAttribute("aria-pressed", String(on));
    }
    renderInline(latex, targetLabel);
    input.disabled = submit.disabled = false;
    output.replaceChildren();
    input.focus();
  }

  async function check(event) {
    event.preventDefault();
    const text = input.value.trim();
    if (!target || !text) return;
    controller?.abort();
    controller = new AbortController();
    const job = controller;
    spinner.hidden = false;
    submit.disabled = true;
    output.replaceChildren(h("span", {class: "hint"}, "checking…"));
    try {
      const reply = await postJSON("/api/check", {robot, target, answer: text}, {
        signal: job.signal,
        onRetry: (seconds) => output.replaceChildren(h("span", {class: "hint"}, `server busy, retrying in ${seconds} s…`)),
      });
      if (job === controller) output.replaceChildren(verdict(reply));
    } catch (error) {
      if (error.name !== "AbortError" && job === controller) output.replaceChildren(problemElement(error));
    } finally {
      if (job === controller) {
        spinner.hidden = true;
        submit.disabled = false;
      }
    }
  }

  select.addEventListener("change", buildGrid);
  form.addEventListener("submit", check);
  element.addEventListener("toggle", () => {
    if (element.open && !built) {
      built = true;
      buildGrid();
    }
  });
  element.addEventListener("click", (event) => event.stopPropagation());  // not a step click
  clearTarget();
  return element;
}

function optionText(result) {
  if (result.label) return result.label;
  const text = {J: "J (Jacobian)", det: "det J", D: "D (inertia matrix)", V: "V (potential energy)",
    phi: "φ (gravity terms)", tau: "τ (joint torques)"}[result.id];
  if (text) return text;
  if (result.id.startsWith("A")) return `A${subscript(result.id.slice(1))}`;
  return `c${subscript("ij" + result.id.slice(1))} (Christoffel symbols)`;
}

function superscript(number) {
  const map = {0: "⁰", 1: "¹", 2: "²", 3: "³", 4: "⁴", 5: "⁵", 6: "⁶", 7: "⁷", 8: "⁸", 9: "⁹"};
  return [...String(number)].map((ch) => map[ch] ?? ch).join("");
}

function subscript(text) {
  const map = {0: "₀", 1: "₁", 2: "₂", 3: "₃", 4: "₄", 5: "₅", 6: "₆", 7: "₇", 8: "₈", 9: "₉", i: "ᵢ", j: "ⱼ"};
  return [...text].map((ch) => map[ch] ?? ch).join("");
}

function verdict(reply) {
  if (reply.correct) {
    return h("div", {class: "checker-verdict correct"},
      h("p", {class: "checker-verdict-title"}, "✓ Correct"),
      reply.hint && reply.hint !== "correct" ? h("p", {class: "checker-hint"}, reply.hint) : "");
  }
  const read = h("span", {class: "checker-read"});
  renderInline(reply.answer.latex, read);
  const parts = [
    h("p", {class: "checker-verdict-title"}, "✗ Not correct"),
    h("p", {class: "checker-hint"}, h("strong", {}, "Hint: "), reply.hint),
    h("p", {class: "checker-readback"}, "Your answer, as read: ", read),
  ];
  const example = reply.counterexample;
  if (example) {
    parts.push(h("div", {class: "checker-counterexample"},
      h("p", {}, ...whereTheyDiffer(example)),
      h("dl", {class: "checker-values"},
        h("dt", {}, "expected"), h("dd", {class: "checker-expected"}, format(example.expected)),
        h("dt", {}, "yours"), h("dd", {class: "checker-yours"}, format(example.answer)))));
  }
  return h("div", {class: "checker-verdict wrong"}, parts);
}

/** "They differ at q1 = …:" — or, for an entry with no joint variable (a constant of D, an A_i's 1), the parameter
 *  values they were compared at, or that they are two different numbers: never an empty "at :". */
function whereTheyDiffer(example) {
  const listed = (values) => Object.entries(values ?? {}).map(([name, value]) => `${name} = ${format(value)}`).join(", ");
  const at = listed(example.q);
  if (at) return ["They differ at ", h("span", {class: "checker-q"}, at), ":"];
  const parameters = listed(example.parameters);
  if (parameters) return ["Neither depends on q; at ", h("span", {class: "checker-parameters"}, parameters), " they are:"];
  return ["They are two different numbers:"];
}

function problemElement(error) {
  const problem = problemOf(error);
  const headline = {
    422: "The answer cannot be read:",
    503: "The server is busy; try again in a moment.",
    504: "Checking took longer than the server's limit.",
    0: "The server cannot be reached.",
  }[problem.status] ?? `The check failed (${problem.status}).`;
  const details = locatedErrors(problem).map((line) => h("li", {}, line));
  return h("div", {class: "checker-verdict problem", role: "alert"},
    h("p", {class: "checker-verdict-title"}, headline),
    problem.detail ? h("p", {class: "checker-detail"}, problem.detail) : "",
    details.length ? h("ul", {}, details) : "");
}

function format(value) {
  return Number.isFinite(value) ? Number(value.toPrecision(6)).toString() : String(value);
}
