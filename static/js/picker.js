// The built-in robot picker (GET /api/robots) and the description under it.

import {h} from "./dom.js";

const CUSTOM = "";

export function createPicker(select, description, {onPick}) {
  let robots = [];
  select.addEventListener("change", () => {
    if (select.value !== CUSTOM) onPick(select.value);
  });

  return {
    setRobots(list) {
      robots = list;
      select.replaceChildren(
        h("option", {value: CUSTOM, disabled: true}, "Custom robot"),
        ...list.map((robot) => h("option", {value: robot.id}, `${robot.name} (${robot.dof} DOF)`)),
      );
    },
    showFailure(message) {
      select.replaceChildren(h("option", {value: CUSTOM}, "built-in robots unavailable"));
      description.textContent = message;
    },
    /** Reflect the state: the base robot, marked "modified" once the draft differs from it. */
    show(state) {
      const known = robots.some((robot) => robot.id === state.base);
      select.value = known ? state.base : CUSTOM;
      const text = state.spec?.description ?? robots.find((robot) => robot.id === state.base)?.description ?? "";
      const revert = known && state.modified
        ? h("button", {type: "button", class: "link-button", onclick: () => onPick(state.base)}, "revert to the built-in")
        : "";
      description.replaceChildren(
        state.modified || !known ? h("span", {class: "badge"}, known ? "modified" : "custom") : "",
        " ", revert, " ", text,
      );
    },
  };
}
