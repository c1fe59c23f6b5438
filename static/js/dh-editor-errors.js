// Problems in the DH editor (dh-editor.js): one found before sending (unreadable JSON, a clashing name), and the
// server's, each located by its JSON path into the spec: the cell is outlined and the message shown beside it,
// under its joint's two rows or its parameter's inputs.

import {h} from "./dom.js";

/** A problem found here, before sending (unreadable JSON, a clashing name); it stays until fixed (message null clears it). */
export function setLocalError(input, message) {
  input.classList.toggle("local-invalid", message !== null);
  input.setAttribute("aria-invalid", String(message !== null || input.classList.contains("invalid")));
  input._localError?.remove();
  input._localError = null;
  if (message === null) return;
  input._localError = h("span", {class: "cell-error local-error", role: "alert"}, message);
  const group = input.closest("tbody.joint, .param");
  if (group) errorSlot(group).append(input._localError);
  else input.after(input._localError);
}

function clearServerErrors(root) {
  root.querySelectorAll(".cell-error:not(.local-error)").forEach((node) => node.remove());
  root.querySelectorAll(".error-slot:empty").forEach((slot) => (slot.closest(".error-row") ?? slot).remove());
  root.querySelectorAll(".invalid").forEach((node) => {
    node.classList.remove("invalid");
    node.removeAttribute("aria-describedby");
  });
  root.querySelectorAll("[aria-invalid]:not(.local-invalid)").forEach((node) => node.removeAttribute("aria-invalid"));
}

/**
 * Outline each of the server's problems (``errors``, its `errors[].loc` JSON paths into the spec) at the element of
 * the editor ``root`` whose data-loc is the longest prefix of its location, the message beside it; one with no such
 * element goes in the general errors. Locations under ``jsonKeys`` (links, bodies, gravity) go to the JSON box.
 * An empty list clears them.
 */
export function showServerErrors(root, errors, jsonKeys) {
  clearServerErrors(root);
  const general = root.querySelector(".general-errors");
  errors.forEach((error, index) => {
    const {target, rest} = locate(root, error.loc ?? [], jsonKeys);
    const text = rest.length ? `${formatPath(rest)}: ${error.msg}` : error.msg;
    if (!target) {
      general.append(h("p", {class: "cell-error"}, error.loc?.length ? `${formatPath(error.loc)}: ${error.msg}` : error.msg));
      return;
    }
    markInvalid(target, `cell-error-${index}`, text);
  });
}

/** The element with the longest data-loc prefix of `loc` (links/bodies/gravity all live in the JSON box). */
function locate(root, loc, jsonKeys) {
  if (jsonKeys.includes(loc[0])) return {target: root.querySelector("#inertials-json"), rest: loc};
  for (let length = loc.length; length > 0; length -= 1) {
    const key = JSON.stringify(loc.slice(0, length));
    const target = root.querySelector(`[data-loc="${CSS.escape(key)}"]`);
    if (target) return {target, rest: loc.slice(length)};
  }
  return {target: null, rest: loc};
}

function markInvalid(target, id, text) {
  target.classList.add("invalid");
  const inputs = target.matches("input, select, textarea") ? [target] : [...target.querySelectorAll("input, select")];
  for (const input of inputs) {
    input.setAttribute("aria-invalid", "true");
    input.setAttribute("aria-describedby", id);
  }
  const label = target.dataset.label;
  const group = target.closest("tbody.joint, .param");
  const message = h("span", {class: "cell-error", id}, label && group ? `${label}: ${text}` : text);
  if (group) errorSlot(group).append(message);
  else target.after(message);
}

/** Messages for a joint go in a line under its two rows; for a parameter, under its inputs. */
function errorSlot(group) {
  const existing = group.querySelector(".error-slot");
  if (existing) return existing;
  // under a joint the line spans the table's columns
  const slot = group.matches("tbody")
    ? h("td", {colspan: group.closest("table").tHead.rows[0].cells.length, class: "error-slot"}) : h("div", {class: "error-slot"});
  group.append(group.matches("tbody") ? h("tr", {class: "error-row"}, slot) : slot);
  return slot;
}

/** ["links", 0, "mass"] → links[0].mass, as the server prints locations. */
function formatPath(loc) {
  return loc.map((part, index) => (typeof part === "number" ? `[${part}]` : index === 0 ? part : `.${part}`)).join("");
}
