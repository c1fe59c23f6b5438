// "IK solutions" under the 3D view (off by default): every inverse-kinematics solution for the current tool pose
// (the pose at the sliders' q, or the gizmo's target after a drag), listed with branch names, joint-limit flags and
// residuals, each other solution drawn by the server as a translucent ghost arm; a click on a solution (in the
// list or on its ghost) takes it. Built on the page API only: page.on, page.send, page.setJointValues.
// The server's page session computes the list (message "ik_solutions", README "The page's session websocket").

import {h} from "./dom.js";
import {formatBrief, formatNumber} from "./format.js";

const REFRESH_MS = 120;  // after the last move (slider, drag): ask for the solutions at the new target
const BRANCH_ORDER = ["shoulder", "elbow", "boom", "wrist"];

export function createIkSolutionsView({toggle, panel}, page) {
  let enabled = false;
  let answer = null;  // the latest ik_solutions message
  let timer = null;

  function refreshSoon() {
    if (!enabled) return;
    clearTimeout(timer);
    timer = setTimeout(() => {
      timer = null;
      if (enabled && page.robot()) page.send({type: "ik_solutions", show: true});
    }, REFRESH_MS);
  }

  function setEnabled(on) {
    enabled = on;
    toggle.checked = on;
    panel.hidden = !on;
    if (on) {
      if (!answer) panel.replaceChildren(h("p", {class: "placeholder"}, "Solving…"));
      refreshSoon();
    } else {
      clearTimeout(timer);
      answer = null;
      if (page.robot()) page.send({type: "ik_solutions", show: false});
    }
  }

  function take(index) {
    const solution = answer?.solutions[index];
    if (!solution) return;
    if (!solution.within_limits) {
      page.showNotice(`Solution ${index + 1} is outside the joint limits: the sliders cannot take it`);
      return;
    }
    page.setJointValues({q: solution.q});
  }

  function render(message) {
    answer = message;
    const joints = page.robot()?.joints ?? [];
    const count = message.solutions.length;
    const target = message.target === "gizmo" ? "the gizmo's target" : "the tool pose at the sliders' q";
    const head = h("p", {class: "ik-summary"},
      h("strong", {}, `${count} solution${count === 1 ? "" : "s"}`), ` for ${target}`,
      h("span", {class: "ik-method"}, ` · ${message.method}: ${message.structure}`));
    const notes = message.degenerate.length
      ? h("ul", {class: "ik-degenerate", "aria-live": "polite"}, message.degenerate.map((note) => h("li", {}, note)))
      : null;
    const rows = message.solutions.map((solution, index) => solutionRow(solution, index, index === message.current, joints));
    const list = h("ol", {class: "ik-list"}, rows);
    panel.replaceChildren(head, ...(notes ? [notes] : []), list,
      h("p", {class: "panel-hint"}, count > 1 ? "Each other solution is a violet ghost in the 3D view; click one (here or its ghost) to take it." : ""));
  }

  function solutionRow(solution, index, current, joints) {
    const branch = BRANCH_ORDER.filter((key) => key in solution.branch).map((key) => `${key} ${solution.branch[key]}`);
    const values = solution.q.map((value, i) => {
      const kind = joints[i]?.type ?? "R";
      return kind === "R" ? `${formatBrief(value * 180 / Math.PI)}°` : `${formatBrief(value)} m`;
    });
    const button = h("button", {
      type: "button", class: "ik-take", disabled: current || !solution.within_limits,
      title: current ? "the arm is here" : solution.within_limits ? "take this solution" : "outside the joint limits",
      onclick: () => take(index),
    }, current ? "the arm" : "take");
    return h("li", {class: `ik-solution${current ? " current" : ""}${solution.within_limits ? "" : " outside"}`,
      dataset: {index: String(index)}},
      h("span", {class: "ik-number"}, String(index + 1)),
      h("span", {class: "ik-branch"}, branch.length ? branch.join(" · ") : "numeric"),
      h("span", {class: "ik-q"}, values.join(", ")),
      h("span", {class: "ik-limits"}, solution.within_limits ? "within limits" : "outside limits"),
      h("span", {class: "ik-residual", title: "‖[Δp; Δφ]‖ by forward kinematics"}, `residual ${formatNumber(solution.residual)}`),
      button);
  }

  toggle.addEventListener("change", () => setEnabled(toggle.checked));
  page.on("numbers", refreshSoon);
  page.on("ik", refreshSoon);
  page.on("accepted", () => { answer = null; refreshSoon(); });
  page.on("message:ik_solutions", (message) => { if (enabled && message.shown) render(message); });
  page.on("message:ik_pick", ({index}) => take(index));
  setEnabled(false);

  return {
    get enabled() { return enabled; },
    get answer() { return answer; },
    setEnabled,
    take,
  };
}
