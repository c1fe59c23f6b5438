// "IK solutions" under the 3D view (off by default): every inverse-kinematics solution for the current tool pose
// (the pose at the sliders' q, or the gizmo's target after a drag), listed with branch names, joint-limit flags and
// residuals, each other solution drawn by the server as a translucent ghost arm; a click on a solution (in the
// list or on its ghost) takes it. Built on the page API only: page.on, page.send, page.setJointValues.
// The server's page session computes the list (message "ik_solutions", docs/api.md "The page's session websocket").
// Below the list, the derivation of the closed form as collapsible KaTeX steps (the `steps` of POST /api/ik, fetched
// once per robot while the control is on).

import {postJSON} from "./api.js";
import {h} from "./dom.js";
import {formatBrief, formatNumber} from "./format.js";
import {renderDisplay, renderInline} from "./math.js";
import {canonicalJSON} from "./state.js";

const REFRESH_MS = 120;  // after the last move (slider, drag): ask for the solutions at the new target
const BRANCH_ORDER = ["shoulder", "elbow", "boom", "wrist"];

export function createIkSolutionsView({toggle, panel}, page) {
  let enabled = false;
  let answer = null;  // the latest ik_solutions message
  let timer = null;
  const steps = createStepsSection(page);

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
      if (!answer) panel.replaceChildren(h("p", {class: "placeholder"}, "Solving…"), steps.element);
      refreshSoon();
      steps.request();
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
      ? h("ul", {class: "ik-degenerate", "aria-live": "polite"},
        message.degenerate.map((note, i) => noteItem(note, message.degenerate_sets?.[i])))
      : null;
    const rows = message.solutions.map((solution, index) => solutionRow(solution, index, index === message.current, joints));
    const list = h("ol", {class: "ik-list"}, rows);
    panel.replaceChildren(head, ...(notes ? [notes] : []), list,
      h("p", {class: "panel-hint"}, count > 1 ? "Each other solution is a violet ghost in the 3D view; click one (here or its ghost) to take it." : ""),
      steps.element);
  }

  /** A degenerate note and the singular set of the kinematics derivation it is (the set the banner names there). */
  function noteItem(note, entry) {
    if (!entry || entry.case === "unreachable") return h("li", {}, note);
    if (!entry.singular_sets.length) return h("li", {}, note, h("span", {class: "ik-set unnamed"}, ` (${entry.reason})`));
    const named = [];
    entry.singular_sets.forEach((set, k) => {
      const condition = h("span", {class: "ik-set-condition"});
      renderInline(set.factor_latex ? `${set.factor_latex} = 0` : set.condition_latex, condition);
      named.push(k ? " or the " : "this is the ", h("strong", {}, set.title), " ", condition);
    });
    return h("li", {}, note, h("span", {class: "ik-set"}, " — ", ...named, " found in the kinematics derivation"));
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
      mergingNote(solution.nearest),
      button);
  }

  /** Near a singular set solutions merge pairwise: say which one this is about to become. */
  function mergingNote(nearest) {
    if (!nearest?.merging) return "";
    return h("span", {class: "ik-merging", title: "max over the joints of |Δq|; it reaches 0 on the singular set"},
      `merging with ${nearest.solution + 1} (Δq ${formatBrief(nearest.distance)})`);
  }

  toggle.addEventListener("change", () => setEnabled(toggle.checked));
  page.on("numbers", refreshSoon);
  page.on("ik", refreshSoon);
  page.on("accepted", () => {
    answer = null;
    refreshSoon();
    if (enabled) steps.request();
  });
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

/** The closed-form derivation (POST /api/ik with steps: true) as a collapsible list of KaTeX steps, one robot at a time. */
function createStepsSection(page) {
  const cache = new Map();  // canonical robot payload → steps
  const body = h("div", {class: "ik-steps-body"}, h("p", {class: "placeholder"}, "Deriving the steps…"));
  const summary = h("summary", {class: "ik-steps-title"}, "How the solutions are derived");
  const element = h("details", {class: "ik-steps"}, summary, body);
  let key = null;
  let controller = null;

  async function request() {
    const robot = page.robotPayload();
    if (!robot) return;
    const wanted = canonicalJSON(robot);
    if (wanted === key) return;
    key = wanted;
    controller?.abort();
    controller = new AbortController();
    if (cache.has(wanted)) return show(cache.get(wanted));
    body.replaceChildren(h("p", {class: "placeholder"}, "Deriving the steps…"));
    try {
      const answer = await postJSON("/api/ik", {robot, q: page.state.q, steps: true}, {signal: controller.signal});
      cache.set(wanted, answer.steps ?? []);
      if (key === wanted) show(answer.steps ?? []);
    } catch (error) {
      if (error.name === "AbortError" || key !== wanted) return;
      key = null;  // asked again when the control is next turned on or a robot accepted
      body.replaceChildren(h("p", {class: "error"}, `The inverse-kinematics steps could not be derived: ${error.message}`));
    }
  }

  function show(list) {
    summary.textContent = `How the solutions are derived (${list.length} step${list.length === 1 ? "" : "s"})`;
    body.replaceChildren(...list.map((step, index) => {
      const math = h("div", {class: "step-math"});
      const item = h("details", {class: "step ik-step"},
        h("summary", {class: "step-title"}, h("span", {class: "step-number"}, String(index + 1)), h("span", {class: "step-name"}, titleText(step.title))),
        math);
      item.addEventListener("toggle", () => {
        if (item.open && !math.childElementCount) renderDisplay(step.latex, math);  // KaTeX when first opened
      });
      return item;
    }));
  }

  return {element, request};
}

/** "R_3^6" in a step title as R with a subscript 3 and a superscript 6. */
function titleText(title) {
  const parts = [];
  let last = 0;
  for (const match of title.matchAll(/\b([A-Za-z]+)_([A-Za-z0-9]+)(?:\^([A-Za-z0-9]+))?/g)) {
    parts.push(title.slice(last, match.index), match[1], h("sub", {}, match[2]), match[3] ? h("sup", {}, match[3]) : null);
    last = match.index + match[0].length;
  }
  parts.push(title.slice(last));
  return parts;
}
