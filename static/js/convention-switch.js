// Switching the DH convention in the editor asks first (issue 20): the same cells mean another arm in the other
// convention (standard row i holds a_i, α_i; modified row i holds a_{i−1}, α_{i−1}), so the student chooses between
// reading the cells as the other convention's parameters and converting the robot (POST /api/convert: the same arm,
// a new table). An in-page <dialog>; the conversion is the server's, the same one as the "DH ↔ modified DH" tab's.

import {locatedErrors, postJSON, problemOf} from "./api.js";
import {h} from "./dom.js";

const NAMES = {standard: "standard (Spong)", modified: "modified (Craig)"};

/**
 * Ask how to switch ``spec`` to the convention ``to``. Resolves to {choice: "reinterpret"}, to
 * {choice: "convert", answer} with the /api/convert answer ({robot, tool, base, same_T, steps}), or to null when
 * the student cancels (Escape, Cancel). A conversion the server refuses is shown in the dialog, which stays open.
 */
export function askConventionSwitch(spec, to) {
  const from = spec.convention ?? "standard";
  return new Promise((resolve) => {
    let controller = null;
    const status = h("p", {class: "switch-status", role: "status", "aria-live": "polite"});
    const reinterpret = h("button", {type: "button", class: "button switch-reinterpret", value: "reinterpret"},
      `Reinterpret the cells as ${to} parameters`);
    const convert = h("button", {type: "button", class: "button button-primary switch-convert", value: "convert"},
      "Convert the robot (same arm, new table)");
    const cancel = h("button", {type: "button", class: "button button-small switch-cancel"}, "Cancel");
    const dialog = h("dialog", {class: "convention-switch", "aria-labelledby": "switch-title"},
      h("h2", {id: "switch-title"}, `Switch to ${NAMES[to]} DH?`),
      h("p", {}, explanation(from, to)),
      h("div", {class: "switch-choices"},
        h("div", {class: "switch-choice"}, reinterpret,
          h("p", {class: "hint"}, `Keep every cell as typed and read it in the ${to} convention: a different arm `
            + "(a textbook table entered under the wrong heading is fixed this way).")),
        h("div", {class: "switch-choice"}, convert,
          h("p", {class: "hint"}, `Rewrite the table in the ${to} convention so that the arm stays the same (the `
            + "server's conversion, as in the \u201cDH \u2194 modified DH\u201d tab; one Undo step)."))),
      status,
      h("div", {class: "switch-actions"}, cancel));

    function close(result) {
      controller?.abort();
      dialog.close();
      dialog.remove();
      resolve(result);
    }

    reinterpret.addEventListener("click", () => close({choice: "reinterpret"}));
    cancel.addEventListener("click", () => close(null));
    dialog.addEventListener("cancel", (event) => {  // Escape
      event.preventDefault();
      close(null);
    });
    convert.addEventListener("click", async () => {
      controller?.abort();
      const job = controller = new AbortController();
      convert.disabled = true;
      status.className = "switch-status";
      status.replaceChildren(h("span", {class: "spinner", "aria-hidden": "true"}), " converting…");
      try {
        const answer = await postJSON("/api/convert", {robot: spec, to}, {signal: job.signal});
        if (job === controller) close({choice: "convert", answer});
      } catch (error) {
        if (error.name === "AbortError" || job !== controller) return;
        const problem = problemOf(error);
        const located = locatedErrors(problem);
        status.className = "switch-status switch-error";
        status.textContent = `The robot cannot be converted: ${located.length ? located.join("; ") : problem.detail ?? problem.title}`;
        convert.disabled = false;
      }
    });

    document.body.append(dialog);
    dialog.showModal();
    convert.focus();
  });
}

function explanation(from, to) {
  const rows = {standard: "aᵢ, αᵢ (the link after joint i)", modified: "aᵢ₋₁, αᵢ₋₁ (the link before joint i)"};
  return `In the ${from} convention row i holds ${rows[from]}; in the ${to} convention it holds ${rows[to]}. `
    + "The same cells therefore describe another arm.";
}

/** A sentence on the fixed transform a converted table cannot hold (null when T0^n is the same). */
export function fixedTransformNote(answer) {
  const n = answer.robot.joints.length;
  if (answer.tool) {
    return `Converted: T0^${n} of this table ends at the last joint; the original tool frame is T0^${n} · T_tool `
      + `with the fixed T_tool = ${matrixText(answer.tool)}, which a ${answer.robot.convention} table cannot hold.`;
  }
  if (answer.base) {
    return `Converted: the original T0^${n} is T_base · T0^${n} of this table, with the fixed T_base = `
      + `${matrixText(answer.base)}, which a ${answer.robot.convention} table cannot hold.`;
  }
  return `Converted: the same arm, the same T0^${n}, written as a ${answer.robot.convention} table.`;
}

function matrixText(matrix) {
  return `[${matrix.entries.map((row) => row.join(", ")).join("; ")}]`;
}
