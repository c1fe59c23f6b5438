// The editable robot: name, convention, DH table (add / remove / reorder rows), parameters, and the
// links, bodies and gravity as JSON. The server validates every cell; its problem `errors[].loc`
// (a JSON path into the spec) outlines the cell and shows the message beside it.

import {askConventionSwitch, fixedTransformNote} from "./convention-switch.js";
import {setLocalError, showServerErrors} from "./dh-editor-errors.js";
import {h} from "./dom.js";
import {parseNumber} from "./format.js";
import {canonicalJSON} from "./state.js";

const CELLS = ["q", "a", "alpha", "d", "theta"];
const COLUMN_COUNT = 2 + CELLS.length;  // i, type, then the cells
const INERTIAL_KEYS = ["links", "bodies", "gravity"];
const INLINE_JSON_WIDTH = 72;

export function createEditor(root, {getSpec, edit}) {
  let serverErrors = [];
  let conversionNote = null;  // {text, spec}: what a conversion left out, shown while the table is the converted one

  /**
   * Apply one edit through the owner (undo, send, persist). Typing in one `field` groups into one undo
   * step; structural edits (rows, types, conventions) are each their own step and rebuild the table.
   */
  function change(field, apply, {structural = false} = {}) {
    edit(structural ? null : field, apply);
    if (structural) render();
  }

  function render() {
    const spec = getSpec();
    const focusedId = document.activeElement?.id;
    const inertialsDraft = root.querySelector(".inertials textarea.local-invalid")?.value;
    root.replaceChildren(
      ...metaFields(spec),
      h("div", {class: "general-errors", role: "alert"}),
      h("div", {class: "table-scroll"}, jointTable(spec)),
      h("div", {class: "editor-actions"},
        h("button", {type: "button", class: "button button-small", id: "add-joint", onclick: addJoint}, "+ Joint")),
      parameterSection(spec),
      inertialSection(spec, inertialsDraft),
    );
    showServerErrors(root, serverErrors, INERTIAL_KEYS);
    if (focusedId) document.getElementById(focusedId)?.focus();
  }

  // ---- name and convention ----

  function metaFields(spec) {
    const name = h("input", {
      id: "spec-name", type: "text", value: spec.name ?? "", dataset: {loc: '["name"]'}, spellcheck: false,
      oninput: (event) => change("name", (s) => { s.name = event.target.value; }),
    });
    const convention = h("select", {
      id: "spec-convention", dataset: {loc: '["convention"]'},
      onchange: (event) => switchConvention(event.target),
    },
    h("option", {value: "standard"}, "standard (Spong)"),
    h("option", {value: "modified"}, "modified (Craig)"));
    convention.value = spec.convention ?? "standard";
    const note = conversionNote && canonicalJSON(conversionNote.spec) === canonicalJSON(spec)
      ? h("p", {class: "convention-note", role: "status"}, conversionNote.text) : null;
    return [h("div", {class: "editor-meta"},
      h("label", {class: "field"}, h("span", {class: "field-label"}, "Name"), name),
      h("label", {class: "field"}, h("span", {class: "field-label"}, "DH convention"), convention)), note ?? ""];
  }

  /** The convention select asks first: reinterpret the cells, or convert the robot (convention-switch.js). */
  async function switchConvention(select) {
    const spec = getSpec();
    const to = select.value;
    select.value = spec.convention ?? "standard";  // unchanged until the student has chosen
    const result = await askConventionSwitch(structuredClone(spec), to);
    if (result?.choice === "reinterpret") {
      conversionNote = null;
      change("convention", (s) => { s.convention = to; }, {structural: true});
    } else if (result?.choice === "convert") {
      const converted = result.answer.robot;
      conversionNote = {text: fixedTransformNote(result.answer), spec: structuredClone(converted)};
      change("convention", (s) => {
        for (const key of Object.keys(s)) delete s[key];
        Object.assign(s, structuredClone(converted));
      }, {structural: true});
    }
    document.getElementById("spec-convention")?.focus();
  }

  // ---- DH table ----

  function jointTable(spec) {
    const modified = spec.convention === "modified";
    const previous = (symbol) => h("span", {}, symbol, h("sub", {}, "i−1"));
    const headers = ["i", "type", "q", modified ? previous("a") : "a", modified ? previous("α") : "α", "d", "θ"];
    const body = (joint, index) => h("tbody", {class: "joint", dataset: {joint: index, loc: JSON.stringify(["joints", index]), label: `joint ${index + 1}`}},
      jointRows(joint, index, spec.joints.length));
    return h("table", {class: "dh-table", dataset: {loc: '["joints"]'}},
      h("thead", {}, h("tr", {}, headers.map((header) => h("th", {scope: "col"}, header)))),
      spec.joints.map(body));
  }

  /** Two lines per joint: the DH cells, then its limits and row buttons (keeps the column narrow). */
  function jointRows(joint, index, count) {
    const number = index + 1;
    const type = h("select", {
      id: `cell-joints-${index}-type`, dataset: {loc: JSON.stringify(["joints", index, "type"])},
      "aria-label": `type of joint ${number}`,
      onchange: (event) => change(`joints.${index}.type`, (s) => { setJointType(s.joints[index], event.target.value); delete s.home; }, {structural: true}),
    }, h("option", {value: "R"}, "R"), h("option", {value: "P"}, "P"));
    type.value = joint.type ?? "R";
    return [
      h("tr", {class: "joint-cells"},
        h("th", {scope: "row", class: "row-number", rowspan: 2}, String(number)),
        h("td", {}, type),
        CELLS.map((key) => h("td", {}, cellInput(joint, index, key)))),
      h("tr", {class: "joint-extra"},
        h("td", {colspan: COLUMN_COUNT - 1},
          h("div", {class: "joint-extra-line"},
            h("span", {class: "limits-label"}, "limits"), limitInputs(joint, index),
            h("span", {class: "unit"}, (joint.type ?? "R") === "P" ? "m" : "rad"),
            h("span", {class: "row-actions"}, rowButtons(index, count))))),
    ];
  }

  function cellInput(joint, index, key) {
    const label = {q: "joint variable", alpha: "α", theta: "θ"}[key] ?? key;
    return h("input", {
      id: `cell-joints-${index}-${key}`, class: `cell cell-${key}`, type: "text", spellcheck: false, autocomplete: "off",
      value: joint[key] ?? "", placeholder: defaultCell(joint, index, key),
      dataset: {loc: JSON.stringify(["joints", index, key]), label},
      "aria-label": `${label} of joint ${index + 1}`,
      oninput: (event) => change(`joints.${index}.${key}`, (s) => setCell(s.joints[index], key, event.target.value)),
    });
  }

  function limitInputs(joint, index) {
    const [low, high] = joint.limits ?? ["", ""];
    const bound = (position, value, word) => h("input", {
      id: `cell-joints-${index}-limits-${position}`, class: "cell cell-limit", type: "text", inputmode: "decimal",
      spellcheck: false, autocomplete: "off", value: String(value), placeholder: "default",
      dataset: {loc: JSON.stringify(["joints", index, "limits", position]), label: `${word} limit`},
      "aria-label": `${word} limit of joint ${index + 1}`,
      oninput: () => change(`joints.${index}.limits`, (s) => { setLimits(s.joints[index], container); delete s.home; }),
    });
    const container = h("div", {class: "limits", dataset: {loc: JSON.stringify(["joints", index, "limits"]), label: "limits"}},
      bound(0, low, "lower"), h("span", {class: "limits-dash", "aria-hidden": "true"}, "…"), bound(1, high, "upper"));
    return container;
  }

  function rowButtons(index, count) {
    const button = (text, label, disabled, onclick) =>
      h("button", {type: "button", class: "icon-button", "aria-label": `${label} joint ${index + 1}`, title: `${label} joint ${index + 1}`, disabled, onclick}, text);
    return [
      button("↑", "Move up", index === 0, () => moveJoint(index, -1)),
      button("↓", "Move down", index === count - 1, () => moveJoint(index, 1)),
      button("✕", "Remove", count === 1, () => removeJoint(index)),
    ];
  }

  function addJoint() {
    change("joints", (spec) => {
      const variable = unusedName(spec, "q", spec.joints.length + 1);
      const hadAllLinks = spec.links && spec.links.length === spec.joints.length;
      spec.joints.push({type: "R", q: variable, a: "0", alpha: "0", d: "0", theta: variable});
      // keep one link per joint so the dynamics stay valid; a massless link changes nothing
      if (hadAllLinks) spec.links.push(masslessLink());
      delete spec.home;  // a library arm's home fits its own joints and limits only
    }, {structural: true});
    root.querySelector(`#cell-joints-${getSpec().joints.length - 1}-a`)?.focus();
  }

  function removeJoint(index) {
    change("joints", (spec) => {
      if (spec.links?.length === spec.joints.length) spec.links.splice(index, 1);
      spec.joints.splice(index, 1);
      delete spec.home;
    }, {structural: true});
  }

  /** Swap a row with its neighbour; its link (inertial data of the same frame) moves with it. */
  function moveJoint(index, offset) {
    change("joints", (spec) => {
      swap(spec.joints, index, index + offset);
      if (spec.links?.length === spec.joints.length) swap(spec.links, index, index + offset);
      delete spec.home;
    }, {structural: true});
    root.querySelector(`tbody[data-joint="${index + offset}"] .row-actions button:not(:disabled)`)?.focus();
  }

  // ---- parameters ----

  function parameterSection(spec) {
    const items = Object.entries(spec.parameters ?? {}).map(([name, value]) => parameterItem(name, value));
    return h("div", {class: "parameters", dataset: {loc: '["parameters"]', label: "parameters"}},
      h("h3", {}, "Parameters"),
      h("div", {class: "param-grid"}, items),
      h("div", {class: "editor-actions"},
        h("button", {type: "button", class: "button button-small", id: "add-parameter", onclick: addParameter}, "+ Parameter")));
  }

  function parameterItem(name, value) {
    // the item's current name, so renames while typing keep addressing the right key
    const item = h("div", {class: "param", dataset: {param: name}});
    const nameInput = h("input", {
      id: `param-name-${name}`, class: "cell cell-param-name", type: "text", value: name, spellcheck: false,
      autocomplete: "off", "aria-label": `name of parameter ${name}`,
      oninput: (event) => renameParameter(item, event.target),
    });
    const valueInput = h("input", {
      id: `param-value-${name}`, class: "cell cell-param-value", type: "text", inputmode: "decimal", spellcheck: false,
      autocomplete: "off", value: String(value), dataset: {loc: JSON.stringify(["parameters", name]), label: name},
      "aria-label": `value of parameter ${name}`,
      oninput: (event) => change(`parameters.${item.dataset.param}`, (s) => {
        s.parameters[item.dataset.param] = parseNumber(event.target.value) ?? event.target.value;
      }),
    });
    const remove = h("button", {
      type: "button", class: "icon-button", title: `Remove parameter ${name}`, "aria-label": `Remove parameter ${name}`,
      onclick: () => change("parameters", (s) => { delete s.parameters[item.dataset.param]; }, {structural: true}),
    }, "✕");
    item.append(h("div", {class: "param-inputs"}, nameInput, h("span", {class: "param-equals", "aria-hidden": "true"}, "="), valueInput, remove));
    return item;
  }

  /** Rename in place, keeping the order; an empty or taken name waits (shown locally) instead of merging. */
  function renameParameter(item, input) {
    const oldName = item.dataset.param;
    const newName = input.value.trim();
    const taken = newName !== oldName && Object.hasOwn(getSpec().parameters, newName);
    setLocalError(input, newName === "" ? "a name is required" : taken ? `${newName} is already a parameter` : null);
    if (newName === "" || taken || newName === oldName) return;
    change(`parameters.rename.${oldName}`, (s) => {
      s.parameters = Object.fromEntries(Object.entries(s.parameters).map(([k, v]) => [k === oldName ? newName : k, v]));
    });
    item.dataset.param = newName;
    item.querySelector(".cell-param-value").dataset.loc = JSON.stringify(["parameters", newName]);
  }

  function addParameter() {
    const name = unusedName(getSpec(), "p", 1);
    change("parameters", (s) => { s.parameters = {...(s.parameters ?? {}), [name]: 0}; }, {structural: true});
    root.querySelector(`[data-param="${name}"] .cell-param-name`)?.select();
  }

  // ---- links, bodies, gravity (JSON) ----

  function inertialSection(spec, draft) {
    const present = Object.fromEntries(INERTIAL_KEYS.filter((key) => key in spec).map((key) => [key, spec[key]]));
    const area = h("textarea", {
      id: "inertials-json", rows: 10, spellcheck: false, dataset: {loc: '["links"]', label: "links, bodies, gravity"},
      "aria-label": "links, bodies and gravity as JSON",
      oninput: (event) => editInertials(event.target),
    }, draft ?? prettyJSON(present));
    const summary = spec.links?.length ? `${spec.links.length} links${spec.bodies?.length ? `, ${spec.bodies.length} bodies` : ""}` : "no links: kinematics only";
    return h("details", {class: "inertials"},
      h("summary", {}, "Masses, inertias, bodies, gravity ", h("span", {class: "summary-note"}, `(${summary})`)),
      h("p", {class: "hint"}, "JSON with the keys ", h("code", {}, "links"), ", ", h("code", {}, "bodies"), " and ",
        h("code", {}, "gravity"), " as in the robot spec; remove ", h("code", {}, "links"), " for a robot without dynamics."),
      area);
  }

  function editInertials(area) {
    let parsed;
    try {
      parsed = JSON.parse(area.value);
    } catch (error) {
      setLocalError(area, `not valid JSON: ${error.message}`);
      return;
    }
    const unknown = parsed && typeof parsed === "object" && !Array.isArray(parsed)
      ? Object.keys(parsed).filter((key) => !INERTIAL_KEYS.includes(key)) : null;
    if (unknown === null || unknown.length) {
      setLocalError(area, unknown === null ? "expected a JSON object" : `unknown key ${unknown[0]}; use links, bodies, gravity`);
      return;
    }
    setLocalError(area, null);
    change("inertials", (s) => {
      for (const key of INERTIAL_KEYS) {
        if (key in parsed) s[key] = parsed[key];
        else delete s[key];
      }
    });
  }

  return {
    render,
    /** Show the server's problems for the latest robot sent (an empty list clears them). */
    showErrors(errors) {
      serverErrors = errors;
      showServerErrors(root, serverErrors, INERTIAL_KEYS);
    },
  };
}

// ---- spec edits (pure helpers) ----

function setCell(joint, key, value) {
  if (value === "") delete joint[key];  // an empty cell means the default
  else joint[key] = value;
}

/** What an empty cell means (docs/spec.md: the driven cell defaults to the joint variable, others to 0). */
function defaultCell(joint, index, key) {
  const variable = joint.q || `q${index + 1}`;
  if (key === "q") return variable;
  const driven = (joint.type ?? "R") === "P" ? "d" : "theta";
  return key === driven ? variable : "0";
}

/** Switching R/P moves the joint variable between θ and d when it sits there alone, and resets the limits. */
function setJointType(joint, type) {
  const variable = joint.q;
  const [from, to] = type === "P" ? ["theta", "d"] : ["d", "theta"];
  if (variable && joint[from] === variable && (joint[to] ?? "0") === "0") {
    joint[to] = variable;
    joint[from] = "0";
  }
  joint.type = type;
  delete joint.limits;  // the defaults differ (±π rad for R, 0…1 m for P)
}

/** Limits as numbers; an unreadable bound is sent as typed so the server locates the problem. */
function setLimits(joint, container) {
  const values = [...container.querySelectorAll("input")].map((input) => input.value.trim());
  if (values.every((value) => value === "")) delete joint.limits;
  else joint.limits = values.map((value) => parseNumber(value) ?? value);
}

function masslessLink() {
  return {mass: "0", com: ["0", "0", "0"], inertia: [["0", "0", "0"], ["0", "0", "0"], ["0", "0", "0"]]};
}

function unusedName(spec, prefix, start) {
  const used = new Set([...Object.keys(spec.parameters ?? {}), ...spec.joints.map((joint) => joint.q)]);
  let index = start;
  while (used.has(`${prefix}${index}`)) index += 1;
  return `${prefix}${index}`;
}

function swap(list, i, j) {
  [list[i], list[j]] = [list[j], list[i]];
}

/** JSON with short arrays and objects on one line (a 3×3 inertia reads as three rows). */
function prettyJSON(value, indent = "") {
  const flat = JSON.stringify(value, null, 1).replace(/\n\s*/g, " ").replace(/\[ /g, "[").replace(/ \]/g, "]").replace(/\{ /g, "{").replace(/ \}/g, "}");
  if (flat.length + indent.length <= INLINE_JSON_WIDTH || value === null || typeof value !== "object") return flat;
  const inner = indent + "  ";
  const items = Array.isArray(value)
    ? value.map((item) => inner + prettyJSON(item, inner))
    : Object.entries(value).map(([key, item]) => `${inner}${JSON.stringify(key)}: ${prettyJSON(item, inner)}`);
  const [open, close] = Array.isArray(value) ? ["[", "]"] : ["{", "}"];
  return `${open}\n${items.join(",\n")}\n${indent}${close}`;
}

