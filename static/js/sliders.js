// One slider + number box per joint of the accepted robot, and q̇, q̈ boxes when it has dynamics.

import {h, variableLabel} from "./dom.js";
import {parseNumber} from "./format.js";

const RATE_KINDS = [["qd", "q̇", "rad/s"], ["qdd", "q̈", "rad/s²"]];

/** onChange(kind, index, value) on every move; onCommit() when a value is settled (drag released, box left). */
export function createSliders(root, {onChange, onCommit}) {
  let signature = null;
  let controls = [];  // per joint: {joint, decimals, slider, box, degrees, typed, qd, qdd, element}

  /** Rebuild only when the joints themselves change, so an edit elsewhere never interrupts a drag. */
  function setJoints(joints, hasDynamics, values) {
    const next = JSON.stringify([joints, hasDynamics]);
    if (next !== signature) {
      signature = next;
      controls = joints.map((joint, index) => jointControls(joint, index, hasDynamics));
      root.replaceChildren(...controls.map((control) => control.element));
    }
    setValues(values);
  }

  function jointControls(joint, index, hasDynamics) {
    const step = sliderStep(joint.limits[1] - joint.limits[0]);
    const decimals = Math.max(0, -Math.round(Math.log10(step)));
    // bounds on the step grid, so round values such as 0 are reachable (limits like ±3.14159 are not)
    const low = Number((Math.ceil(joint.limits[0] / step - 1e-9) * step).toFixed(decimals));
    const high = Number((Math.floor(joint.limits[1] / step + 1e-9) * step).toFixed(decimals));
    const unit = joint.type === "P" ? "m" : "rad";
    const slider = h("input", {type: "range", id: `q-${index}`, min: low, max: high, step, class: "slider"});
    const box = h("input", {type: "number", id: `q-${index}-value`, min: low, max: high, step, class: "number-box",
      "aria-label": `${joint.name} in ${unit}`});
    const degrees = h("span", {class: "degrees", "aria-hidden": "true"});
    const control = {joint, decimals, slider, box, degrees};

    slider.addEventListener("input", () => {
      const value = Number(slider.valueAsNumber.toFixed(decimals));  // exactly on the step grid
      box.value = value.toFixed(decimals);
      showDegrees(control, value);
      onChange("q", index, value);
    });
    // a typed value is kept exactly (π/6 is not on the slider's grid), only clamped to the limits
    box.addEventListener("input", () => {
      const typed = parseNumber(box.value);
      if (typed === null) return;
      control.typed = clamp(typed, low, high);
      slider.value = control.typed;
      showDegrees(control, control.typed);
      onChange("q", index, control.typed);
    });
    box.addEventListener("change", () => {
      if (control.typed !== undefined) box.value = String(control.typed);
      control.typed = undefined;
      onCommit();
    });
    slider.addEventListener("change", onCommit);

    const rows = [h("div", {class: "slider-row"},
      h("label", {class: "joint-name", for: `q-${index}`}, variableLabel(joint.name)),
      slider, box,
      h("span", {class: "unit"}, unit, degrees))];
    if (hasDynamics) rows.push(rateRow(control, index, unit));
    control.element = h("div", {class: "joint-control", dataset: {joint: index}}, rows);
    return control;
  }

  function rateRow(control, index, unit) {
    const inputs = RATE_KINDS.map(([kind, symbol, rateUnit]) => {
      const input = h("input", {type: "number", id: `${kind}-${index}`, step: 0.1, value: 0, class: "number-box rate-box"});
      input.addEventListener("input", () => {
        const value = parseNumber(input.value);
        if (value !== null) onChange(kind, index, value);
      });
      input.addEventListener("change", onCommit);
      control[kind] = input;
      const shownUnit = unit === "m" ? rateUnit.replace("rad", "m") : rateUnit;
      return h("label", {class: "rate", for: input.id},
        h("span", {class: "rate-symbol"}, symbol, h("sub", {}, String(index + 1))), input,
        h("span", {class: "unit"}, shownUnit));
    });
    return h("div", {class: "rate-row"}, inputs);
  }

  /** Show values without firing change events (used on load, undo and inverse-kinematics drags). */
  function setValues({q, qd, qdd}) {
    controls.forEach((control, index) => {
      setJointValue(control, q[index] ?? 0);
      if (control.qd && document.activeElement !== control.qd) control.qd.value = qd[index] ?? 0;
      if (control.qdd && document.activeElement !== control.qdd) control.qdd.value = qdd[index] ?? 0;
    });
  }

  function setJointValue(control, value) {
    control.slider.value = value;
    if (document.activeElement !== control.box) control.box.value = Number(value).toFixed(control.decimals);
    showDegrees(control, value);
  }

  /** No sliders while another robot loads: the old robot's would steer the wrong arm. */
  function clear(message) {
    signature = null;
    controls = [];
    root.replaceChildren(h("p", {class: "placeholder"}, message));
  }

  return {setJoints, setValues, clear};
}

function showDegrees(control, value) {
  if (control.joint.type !== "P") control.degrees.textContent = ` ${(value * 180 / Math.PI).toFixed(1)}°`;
}

/** A round step giving about a thousand positions over the joint's range. */
function sliderStep(range) {
  return 10 ** Math.floor(Math.log10(range / 1000));
}

function clamp(value, low, high) {
  return Math.min(high, Math.max(low, value));
}
