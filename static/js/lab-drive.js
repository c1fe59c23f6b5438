// One drive's column of the drive-train lab (lab.js): its DH table and closing bodies, D(q), the nonzero
// Christoffel symbols and τ from its derivation with the coupling terms highlighted, and D and c_ijk at q.
// Rendering only, from the served answers.

import {h} from "./dom.js";
import {formatNumber} from "./format.js";
import {renderDisplay, renderInline} from "./math.js";

const COUPLING_COLOUR = "#b45309";

/** D(q) with the coupling d_kj coloured, its entries, the nonzero c_ijk and τ_k term by term (then in full). */
export function driveTerms(dynamics, spec) {
  const variables = spec.joints.map((joint, i) => joint.q ?? `q${i + 1}`);
  const n = variables.length;
  const entries = dynamics.D.entries;
  const latexEntries = matrixCells(dynamics.D.latex);
  const symbols = [];  // D written with d_kj, the coupling ones coloured
  for (let k = 0; k < n; k += 1) {
    symbols.push(entries[k].map((expr, j) => {
      if (expr === "0") return "0";
      const symbol = `d_{${k + 1}${j + 1}}`;
      return j === k ? symbol : `\\textcolor{${COUPLING_COLOUR}}{${symbol}}`;
    }).join(" & "));
  }
  const matrix = h("div", {class: "lab-math lab-matrix"});
  renderDisplay(`D(q) = \\begin{bmatrix}${symbols.join(" \\\\ ")}\\end{bmatrix}`, matrix);

  const dList = h("ul", {class: "lab-terms"});
  for (let k = 0; k < n; k += 1) {
    for (let j = k; j < n; j += 1) {
      if (entries[k][j] === "0" && j !== k) continue;
      const name = j === k ? `d_{${k + 1}${k + 1}}` : `d_{${k + 1}${j + 1}} = d_{${j + 1}${k + 1}}`;
      const coupling = j !== k;
      const varies = variables.filter((v) => dependsOn(entries[k][j], v));
      const item = h("li", {class: coupling ? "lab-coupling" : varies.length ? "lab-varies" : "", dataset: {entry: `${k + 1},${j + 1}`},
        title: coupling ? "coupling: the acceleration of one joint needs torque at the other" : varies.length ? `depends on ${varies.join(", ")}` : "constant"});
      renderInline(`${name} = ${latexEntries?.[k]?.[j] ?? entries[k][j]}`, item);
      dList.append(item);
    }
  }

  const cList = h("ul", {class: "lab-terms"});
  for (const c of dynamics.christoffel) {
    const item = h("li", {class: "lab-coupling", dataset: {christoffel: `${c.i}${c.j}${c.k}`}});
    renderInline(`c_{${c.i}${c.j}${c.k}} = ${c.latex}`, item);
    cList.append(item);
  }
  if (!dynamics.christoffel.length) cList.append(h("li", {class: "placeholder"}, "none: every c_ijk is 0"));

  const tauList = h("div", {class: "lab-tau"});
  for (let k = 0; k < n; k += 1) tauList.append(tauRow(k, entries, dynamics, variables));
  const full = h("details", {class: "lab-full"}, h("summary", {}, "τ in full"));
  for (const [k, tau] of dynamics.tau.entries()) {
    const block = h("div", {class: "lab-math"});
    renderDisplay(`\\tau_{${k + 1}} = ${tau.latex}`, block);
    full.append(block);
  }

  return [
    h("h4", {}, "Inertia matrix"), matrix, dList,
    h("h4", {}, "Christoffel symbols (nonzero)"), cList,
    h("h4", {}, "Joint torques"), tauList, full];
}

/** τ_k = Σ_j d_kj q̈_j + Σ_ij c_ijk q̇_i q̇_j + φ_k with the terms present in this robot, the coupling ones boxed. */
function tauRow(k, entries, dynamics, variables) {
  const n = variables.length;
  const terms = [];
  for (let j = 0; j < n; j += 1) {
    if (entries[k][j] !== "0") terms.push({latex: `d_{${k + 1}${j + 1}}\\ddot{q}_{${j + 1}}`, coupling: j !== k});
  }
  const nonzero = new Set(dynamics.christoffel.filter((c) => c.k === k + 1).map((c) => `${c.i},${c.j}`));
  for (let i = 1; i <= n; i += 1) {
    for (let j = i; j <= n; j += 1) {
      if (!nonzero.has(`${i},${j}`) && !nonzero.has(`${j},${i}`)) continue;
      const latex = i === j ? `c_{${i}${i}${k + 1}}\\dot{q}_{${i}}^{2}` : `2c_{${i}${j}${k + 1}}\\dot{q}_{${i}}\\dot{q}_{${j}}`;
      terms.push({latex, coupling: true, christoffel: true});
    }
  }
  const phi = dynamics.phi[k];
  if (phi && phi.expr !== "0") {
    const on = variables.filter((v) => dependsOn(phi.expr, v));
    const args = on.map((v) => v.replace(/^([A-Za-z]+)_?(\d+)$/, "$1_{$2}")).join(", ");
    terms.push({latex: `\\phi_{${k + 1}}(${args})`, coupling: on.some((v) => v !== variables[k])});
  }
  const row = h("p", {class: "lab-tau-row", dataset: {tau: String(k + 1)}});
  const lead = h("span", {class: "lab-term-lead"});
  renderInline(`\\tau_{${k + 1}} =`, lead);
  row.append(lead);
  terms.forEach((term, index) => {
    if (index) row.append(h("span", {class: "lab-plus"}, "+"));
    const span = h("span", {class: term.coupling ? "lab-term lab-coupling" : "lab-term", dataset: term.christoffel ? {christoffel: "term"} : {}});
    renderInline(term.latex, span);
    row.append(span);
  });
  if (!terms.length) row.append(h("span", {class: "lab-term"}, "0"));
  return row;
}

/** D at q, the coupling entries coloured. */
export function numericD(D) {
  const table = h("table", {class: "lab-d"});
  D.forEach((row, k) => table.append(h("tr", {}, row.map((value, j) => h("td", {
    class: j !== k ? "lab-coupling" : "", dataset: {d: `${k + 1},${j + 1}`, value: String(value)},
    title: `d${k + 1}${j + 1} = ${value}`,
  }, formatNumber(value))))));
  return table;
}

/** The c_ijk at q that are not identically zero for this robot (``dynamics``: its derivation, if it has come). */
export function numericChristoffel(values, dynamics) {
  const symbolic = new Set((dynamics?.christoffel ?? []).map((c) => `${c.i}${c.j}${c.k}`));
  const shown = values.filter((c) => symbolic.has(`${c.i}${c.j}${c.k}`) || c.value !== 0);
  if (!shown.length) return h("p", {class: "lab-small"}, "every c_ijk = 0 here");
  return h("p", {class: "lab-small"}, shown.flatMap((c, index) => [index ? ", " : "",
    h("span", {class: "lab-num"}, "c", h("sub", {}, `${c.i}${c.j}${c.k}`), ` = ${formatNumber(c.value)}`)]));
}

/** True when an expression (in the spec's expression language) mentions the name as a whole word. */
function dependsOn(expr, name) {
  return new RegExp(`(^|[^A-Za-z0-9_])${name.replace(/[^A-Za-z0-9_]/g, "")}($|[^A-Za-z0-9_])`).test(expr);
}

/** The cells of a served \begin{bmatrix}…\end{bmatrix}: rows split at top-level \\, cells at top-level &; null if not one. */
function matrixCells(latex) {
  const match = /^\s*\\begin\{bmatrix\}([\s\S]*)\\end\{bmatrix\}\s*$/.exec(latex ?? "");
  if (!match) return null;
  const rows = [[]];
  let depth = 0;
  let cell = "";
  const body = match[1];
  for (let i = 0; i < body.length; i += 1) {
    const ch = body[i];
    if (ch === "\\" && body[i + 1] === "\\" && depth === 0) {
      rows.at(-1).push(cell.trim());
      rows.push([]);
      cell = "";
      i += 1;
    } else if (ch === "\\") {
      cell += ch + (body[i + 1] ?? "");  // an escaped character (\{, \&) stays in the cell
      i += 1;
    } else if (ch === "&" && depth === 0) {
      rows.at(-1).push(cell.trim());
      cell = "";
    } else {
      if (ch === "{") depth += 1;
      if (ch === "}") depth -= 1;
      cell += ch;
    }
  }
  rows.at(-1).push(cell.trim());
  return rows;
}

/** The serial DH table of a spec as an HTML table (cells as written, in the expression language). */
export function dhTable(spec) {
  const modified = spec.convention === "modified";
  const heads = modified ? ["i", "αᵢ₋₁", "aᵢ₋₁", "θᵢ", "dᵢ"] : ["i", "θᵢ", "dᵢ", "aᵢ", "αᵢ"];
  const keys = modified ? ["alpha", "a", "theta", "d"] : ["theta", "d", "a", "alpha"];
  return h("table", {class: "lab-dh"},
    h("thead", {}, h("tr", {}, heads.map((head) => h("th", {}, head)))),
    h("tbody", {}, spec.joints.map((joint, i) => h("tr", {},
      h("td", {}, `${i + 1} ${joint.type}`),
      keys.map((key) => h("td", {class: key === (joint.type === "P" ? "d" : "theta") ? "lab-variable" : ""}, String(joint[key] ?? "0")))))));
}

/** The closing links of a spec: each body, the frame it hangs from, its chain and mass. */
export function bodiesList(spec) {
  return h("ul", {class: "lab-bodies"}, spec.bodies.map((body) => h("li", {},
    h("strong", {}, body.name), ` from frame ${body.frame}: `,
    body.chain.flatMap((row, index) => [index ? " · " : "", h("code", {}, `θ = ${row.theta}, a = ${row.a}`)]),
    ` (mass ${body.mass})`)));
}
