// The numbers panel: plain tables whose cells are created once per robot shape and then only have
// their text replaced, so a slider drag re-renders in well under a millisecond (no KaTeX here).

import {h} from "./dom.js";
import {formatNumber} from "./format.js";
import {renderInline} from "./math.js";

const TWIST_ROWS = ["v_x", "v_y", "v_z", "\\omega_x", "\\omega_y", "\\omega_z"];

export function createNumbersPanel(root) {
  let shape = null;
  let fields = null;  // name → update(numbers)

  function render(numbers) {
    const dof = numbers.jacobian[0]?.length ?? 0;
    const dynamics = "D" in numbers;
    const next = `${dof}:${dynamics}`;
    if (next !== shape) {
      shape = next;
      fields = build(dof, dynamics);
    }
    for (const update of fields) update(numbers);
    root.classList.toggle("near-singular", Boolean(numbers.near_singular));
  }

  function build(dof, dynamics) {
    const indices = Array.from({length: dof}, (_, i) => String(i + 1));
    const T = matrixField("T", `T_0^{${dof}}`, 4, 4, {});
    const J = matrixField("jacobian", "J", 6, dof, {rows: TWIST_ROWS, columns: indices, latexRows: true});
    const sigma = vectorField("singular_values", "\\sigma", dof, (n) => n.singular_values);
    const metrics = scalarFields([
      ["rank", "rank", null, (n) => String(n.rank)],
      ["manipulability", "manipulability", "w", (n) => formatNumber(n.manipulability)],
      ["condition_number", "condition number", "\\kappa", (n) => formatNumber(n.condition_number)],
    ]);
    const warnings = warningList();
    const parts = [T, J, sigma, metrics, warnings];
    const groups = [h("div", {class: "numbers-group"}, T.element, J.element),
      h("div", {class: "numbers-group numbers-metrics"}, sigma.element, metrics.element), warnings.element];
    if (dynamics) {
      const D = matrixField("D", "D(q)", dof, dof, {rows: indices, columns: indices});
      const C = matrixField("C", "C(q,\\dot q)", dof, dof, {rows: indices, columns: indices});
      const phi = vectorField("gravity", "\\phi(q)", dof, (n) => n.gravity);
      const tau = vectorField("tau", "\\tau", dof, (n) => n.tau);
      parts.push(D, C, phi, tau);
      groups.push(h("h3", {class: "numbers-heading"}, "Dynamics"),
        h("div", {class: "numbers-group"}, D.element, C.element),
        h("div", {class: "numbers-group numbers-metrics"}, phi.element, tau.element));
    }
    root.replaceChildren(...groups);
    return parts.map((part) => part.update);
  }

  return {render};
}

function caption(latex) {
  const element = h("span", {class: "number-caption"});
  renderInline(latex, element);
  return element;
}

/** A matrix; optional `rows`/`columns` label the margins (row labels in LaTeX when `latexRows`). */
function matrixField(name, latex, rowCount, columnCount, {rows, columns, latexRows = false}) {
  const cells = [];
  const body = Array.from({length: rowCount}, (_, i) => {
    const rowCells = Array.from({length: columnCount}, () => h("td", {}, ""));
    cells.push(rowCells);
    if (!rows) return h("tr", {}, rowCells);
    const header = h("th", {scope: "row"}, latexRows ? "" : rows[i]);
    if (latexRows) renderInline(rows[i], header);
    return h("tr", {}, header, rowCells);
  });
  const head = columns && h("thead", {}, h("tr", {}, rows ? h("th", {}) : "", columns.map((column) => h("th", {scope: "col"}, column))));
  const table = h("table", {class: "matrix", dataset: {number: name}}, head, h("tbody", {}, body));
  return {
    element: h("figure", {class: "number-block"}, h("figcaption", {}, caption(latex)), h("div", {class: "matrix-scroll"}, table)),
    update(numbers) {
      const values = numbers[name];
      cells.forEach((row, i) => row.forEach((cell, j) => setText(cell, formatNumber(values[i]?.[j]))));
    },
  };
}

function vectorField(name, latex, length, read) {
  const cells = Array.from({length}, () => h("td", {}, ""));
  const table = h("table", {class: "matrix vector", dataset: {number: name}},
    h("thead", {}, h("tr", {}, cells.map((_, i) => h("th", {scope: "col"}, String(i + 1))))),
    h("tbody", {}, h("tr", {}, cells)));
  return {
    element: h("figure", {class: "number-block"}, h("figcaption", {}, caption(latex)), h("div", {class: "matrix-scroll"}, table)),
    update(numbers) {
      const values = read(numbers) ?? [];
      cells.forEach((cell, i) => setText(cell, formatNumber(values[i])));
    },
  };
}

/** Scalars in a definition list: [data-number name, words, LaTeX symbol or null, read]. */
function scalarFields(entries) {
  const values = entries.map(([name]) => h("dd", {dataset: {number: name}}, ""));
  const items = entries.flatMap(([, words, symbol], i) => [h("dt", {}, words, symbol ? " " : "", symbol ? caption(symbol) : ""), values[i]]);
  return {
    element: h("dl", {class: "scalars"}, items),
    update(numbers) {
      entries.forEach(([, , , read], i) => setText(values[i], read(numbers)));
    },
  };
}

function warningList() {
  const list = h("ul", {class: "warnings", "aria-live": "polite"});
  let shown = "";
  return {
    element: list,
    update(numbers) {
      const warnings = numbers.warnings ?? [];
      const key = warnings.join("\n");
      if (key === shown) return;
      shown = key;
      list.replaceChildren(...warnings.map((warning) => h("li", {}, warning)));
    },
  };
}

function setText(element, text) {
  if (element.textContent !== text) element.textContent = text;
}
