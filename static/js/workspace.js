// The reachable workspace of the simulation panel: tool positions of random joint values within the limits, drawn
// in the 3D view by the server (a session `workspace` message) and coloured by manipulability. See docs/simulation.md.

import {h} from "./dom.js";
import {formatNumber} from "./format.js";

const WORKSPACE_SAMPLES = [2000, 5000, 20000];
const ANSWER_WAIT_MS = 15000;  // a problem answer goes to the page's notice: the button works again after this
// viridis (as drawn by the server, app/viewer/scene.py) at 9 points, for the legend
const VIRIDIS_CSS = ["#440154", "#472d7b", "#3b528b", "#2c728e", "#21918c", "#28ae80", "#5ec962", "#addc30", "#fde725"];

/** The workspace section ({element, robotChanged(robot)}): a new robot (or session) has no workspace drawn. */
export function createWorkspaceSection(page) {
  let robot = null;          // the accepted robot the section is shown for
  let shown = false;
  let pending = false;

  const samples = h("select", {class: "workspace-samples", "aria-label": "Workspace samples"},
    WORKSPACE_SAMPLES.map((n) => h("option", {value: n, selected: n === 5000}, `${n.toLocaleString("en")} samples`)));
  const button = h("button", {type: "button", class: "button button-small workspace-toggle", "aria-pressed": "false"}, "Show workspace");
  const info = h("span", {class: "workspace-info", role: "status"});
  const legend = h("span", {class: "workspace-legend", hidden: true},
    h("span", {class: "legend-low"}, "μ = 0"),
    h("span", {class: "legend-bar", style: `background: linear-gradient(to right, ${VIRIDIS_CSS.join(", ")})`}),
    h("span", {class: "legend-high"}, ""));
  const element = h("section", {class: "sim-section workspace", "aria-label": "Reachable workspace"},
    h("div", {class: "sim-controls"},
      h("h3", {class: "sim-heading"}, "Reachable workspace"),
      samples, button, legend, info));

  function setShown(value) {
    shown = value;
    pending = false;
    button.disabled = false;
    button.textContent = shown ? "Hide workspace" : "Show workspace";
    button.setAttribute("aria-pressed", String(shown));
    legend.hidden = !shown;
  }

  button.addEventListener("click", () => {
    if (!robot || pending) return;
    pending = true;
    button.disabled = true;
    if (shown) {
      page.send({type: "workspace", clear: true});
    } else {
      info.textContent = "sampling…";
      page.send({type: "workspace", samples: Number(samples.value), seed: 0});
    }
    setTimeout(() => {
      if (pending) {
        setShown(shown);
        info.textContent = "";
      }
    }, ANSWER_WAIT_MS);
  });

  page.on("message:workspace", (message) => {
    setShown(Boolean(message.shown));
    if (!message.shown) {
      info.textContent = "";
      return;
    }
    legend.querySelector(".legend-high").textContent = `μ ≥ ${formatNumber(message.color_range[1])}`;
    legend.title = `yellow from the 95th percentile of the samples' manipulability up; the largest is ${formatNumber(message.manipulability.max)}`;
    info.textContent = `${message.points.toLocaleString("en")} tool positions of random joint values within the limits, `
      + "coloured by manipulability (dark: near a singularity)";
  });

  return {
    element,
    robotChanged(accepted) {
      robot = accepted;
      setShown(false);  // the server dropped the drawn workspace with the old robot
      info.textContent = "";
    },
  };
}
