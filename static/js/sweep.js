// The joint sweep of the simulation panel: the manipulability and the smallest singular value as one joint goes
// over its limits with the others at the sliders (POST /api/sweep), redone once the other joints settle.
// See docs/simulation.md.

import {postJSON} from "./api.js";
import {debounce, h} from "./dom.js";
import {formatBrief} from "./format.js";
import {createPlot} from "./plot.js";

const SWEEP_STEPS = 200;
const SWEEP_FOLLOW_MS = 400;   // the sweep is redone this long after the other joints stop moving

/**
 * The sweep section ({element, build(robot), data, width}). ``isPlaying()`` says whether a simulation is playing
 * (no sweep is redone meanwhile); ``problemText(error)`` words a failed request as the rest of the panel does.
 */
export function createSweepSection(page, {isPlaying, problemText}) {
  let robot = null;
  let joint = 1;             // q2 at first: the elbow of most textbook arms
  let sweptAt = null;        // q the last sweep was made at
  let controller = null;
  let plot = null;

  const select = h("select", {class: "sweep-joint", "aria-label": "Joint to sweep"});
  const button = h("button", {type: "button", class: "button button-small sweep-run"}, "Sweep");
  const status = h("span", {class: "sweep-status", role: "status"});
  const plotBox = h("div", {class: "plot plot-sweep"});
  const figure = h("figure", {class: "plot-figure"}, plotBox);
  // a sweep singular at every step has no curve to show, only round-off: it is said in words instead
  const singular = h("p", {class: "sweep-singular", role: "note", hidden: true});
  const element = h("section", {class: "sim-section sweep", "aria-label": "Joint sweep"},
    h("div", {class: "sim-controls"},
      h("h3", {class: "sim-heading"}, "Joint sweep"),
      h("label", {class: "sim-field"}, "Sweep", select, "over its limits, the others at the sliders"),
      button, status),
    singular, figure);

  function build(accepted) {
    controller?.abort();
    robot = accepted;
    joint = Math.min(joint, accepted.joints.length - 1);
    select.replaceChildren(...accepted.joints.map((j, i) => h("option", {value: i, selected: i === joint}, j.name)));
    plot?.destroy();
    plot = createPlot(plotBox, {
      title: "Singularity measures along the sweep", xLabel: accepted.joints[joint].name,
      series: [{label: "manipulability μ", stroke: "#1d5fc4", width: 2, scale: "mu"}, {label: "smallest σ", stroke: "#d9480f", width: 2, scale: "sigma"}],
      axes: [{label: "μ", scale: "mu"}, {label: "σ_min", scale: "sigma", side: 1}],
    });
    sweptAt = null;
    run();
  }

  async function run() {
    if (!robot || !page.robot()) return;  // no robot accepted (one is loading): q may not be its
    const q = page.state.q.slice();
    controller?.abort();
    const job = controller = new AbortController();
    status.textContent = "sweeping…";
    try {
      const answer = await postJSON("/api/sweep", {robot: page.robotPayload(), q, joint: joint + 1, steps: SWEEP_STEPS}, {signal: job.signal});
      if (job !== controller) return;
      sweptAt = q;
      // μ at a singular step is a product of round-off (1e-17…): plotted as the 0 it is, as σ_min already comes
      const mu = answer.manipulability.map((value, i) => (answer.singular[i] ? 0 : value));
      plot.setData([answer.values, mu, answer.smallest_singular_value]);
      plot.setMarker(page.state.q[joint]);
      singular.hidden = !answer.singular_throughout;
      singular.textContent = answer.singular_throughout ? singularThroughoutText(answer) : "";
      figure.hidden = answer.singular_throughout;
      status.textContent = sweepSummary(answer);
      status.classList.remove("sim-error");
    } catch (error) {
      if (error.name === "AbortError" || job !== controller) return;
      status.textContent = problemText(error);
      status.classList.add("sim-error");
    }
  }

  const follow = debounce(() => {
    if (!isPlaying()) run();
  }, SWEEP_FOLLOW_MS);

  page.on("numbers", () => {
    if (!robot || !plot) return;
    plot.setMarker(page.state.q[joint]);
    // the curve depends on the other joints: redo it once they settle (not during a playback)
    if (sweptAt && !isPlaying() && page.state.q.some((value, i) => i !== joint && Math.abs(value - sweptAt[i]) > 1e-9)) follow();
  });

  select.addEventListener("change", () => {
    joint = Number(select.value);
    build(robot);
  });
  button.addEventListener("click", run);

  return {
    element,
    build,
    get data() { return plot?.data ?? null; },
    get width() { return plot?.width ?? 0; },
  };
}

/** Where the sweep comes near a singularity: the local minima of σ_min below 5 % of its largest value.  The server
 * reports σ_min as 0 at a singular step (round-off: at most 1e-12 σ_1), so a sweep singular throughout has no dips. */
function sweepSummary(answer) {
  const sigma = answer.smallest_singular_value;
  const top = Math.max(...sigma);
  const dips = answer.values.filter((_, i) => sigma[i] <= (sigma[i - 1] ?? Infinity) && sigma[i] <= (sigma[i + 1] ?? Infinity)
    && sigma[i] < 0.05 * top);
  if (answer.singular_throughout || !(top > 0)) return `singular all along ${answer.variable}'s range`;
  if (!dips.length) return `σ_min stays above ${formatBrief(0.05 * top)} (5 % of its largest value): no singularity along ${answer.variable}`;
  return `near singular (σ_min dips toward 0) at ${answer.variable} ≈ ${dips.map((v) => formatBrief(v)).join(", ")}`;
}

/** The words shown instead of the plot when every step of the sweep is singular. */
function singularThroughoutText(answer) {
  const [low, high] = answer.limits.map((value) => formatBrief(value));
  return `Singular along the whole sweep: with the other joints where the sliders put them, the Jacobian loses rank at `
    + `every value of ${answer.variable} from ${low} to ${high} (σ_min is round-off, at most 10⁻¹² σ_1, at all `
    + `${answer.values.length} steps), so no value of ${answer.variable} leaves this singularity. Move another joint `
    + `out of it to see the curves.`;
}
