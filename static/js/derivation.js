// The derivation panel: POST /api/kinematics (and /api/dynamics) for the accepted robot, every step
// as a collapsible section rendered with KaTeX in idle time, a progress indicator, and clear errors.
// Answers are staged (docs/contract.md, "Staged answers"): the first POST answers within FIRST_BUDGET_S
// with the parts that exist (A_i, T, J; D), and the page asks again while a part is running, showing
// each part's steps as they arrive and the status of the parts still running.

import {locatedErrors, postJSON, problemOf} from "./api.js";
import {checkableResults, createChecker} from "./checker.js";
import {copyText, debounce, flashLabel, h} from "./dom.js";
import {createStepFitter} from "./fit.js";
import {canonicalJSON} from "./state.js";
import {renderDisplay} from "./math.js";

const DEBOUNCE_MS = 600;
const CACHE_SIZE = 12;
const OPEN_ALL_UP_TO = 16;  // longer sections (a 6R's ~150 dynamics steps) open only their ends:
const OPEN_LAST = 4;        // the setup (first step) and the results (last steps)
const RENDER_BUDGET_MS = 12;
const LARGE_LATEX = 8000;   // KaTeX needs ~0.1–0.4 s for these (a 6R's C and τ): only when opened
const QUIET_MS = 400;       // background rendering waits while the user drags a slider or types
const FIRST_BUDGET_S = 1;   // the first answer: as soon as the first part is there (+ up to 1 s for the rest)
const POLL_BUDGET_S = 1.5;  // then: ask again, each answer at most this late after a part arrives
const PART_NAMES = {
  kinematics: "A_i, T and J", singularity: "singularity analysis (det J)",
  D: "inertia matrix D", christoffel: "Christoffel symbols", C: "Coriolis matrix C", phi: "V and φ", tau: "torques τ",
};

export function createDerivationPanel(root, progressElement) {
  const progress = createProgress(progressElement);
  const fitter = createStepFitter();
  const renderer = createStepRenderer((step) => fitter.fit(step));
  // a resized column (the drag handle, the window) lays the wide steps out again
  const refit = debounce(() => fitter.refit(root.querySelectorAll("details.step[open]")), 200);
  let columnWidth = 0;
  new ResizeObserver(() => {  // only a new width: the column also grows taller as steps render
    if (root.clientWidth === columnWidth) return;
    columnWidth = root.clientWidth;
    refit();
  }).observe(root);
  const cache = new Map();  // "kind:robot" → answer
  let current = null;       // {key, controller}
  let currentStep = null;
  let userSelected = false;  // until the user opens or clicks a step, the first one is current
  // steps opened by the page (initially, "expand all"): their toggle event must not render them at
  // once, the idle renderer has them
  const openedByPage = new WeakSet();

  const schedule = debounce(derive, DEBOUNCE_MS);

  /** Derive for a robot the server accepted; answers for an older robot are discarded. */
  function request(robot, hasDynamics) {
    const key = canonicalJSON(robot);
    if (current?.key === key && current.hasDynamics === hasDynamics) return;
    current?.controller.abort();
    current = {key, hasDynamics, controller: new AbortController()};
    schedule(robot, current);
  }

  async function derive(robot, job) {
    const kinds = job.hasDynamics ? ["kinematics", "dynamics"] : ["kinematics"];
    const sections = kinds.map((kind) => createSection(kind));
    root.replaceChildren(...sections.map((section) => section.element));
    currentStep = null;
    userSelected = false;
    const pending = kinds.filter((kind) => !cache.has(`${kind}:${job.key}`));
    if (pending.length) progress.start(pending);
    else progress.stop();  // an earlier robot's derivation may still be showing its progress
    await Promise.all(kinds.map((kind, i) => deriveOne(kind, robot, job, sections[i])));
    if (job === current) progress.stop();
  }

  async function deriveOne(kind, robot, job, section) {
    const cacheKey = `${kind}:${job.key}`;
    let answer = cache.get(cacheKey);
    try {
      if (answer) section.showAnswer(answer, robot);
      for (let budget = FIRST_BUDGET_S; !answer || answer.status === "running"; budget = POLL_BUDGET_S) {
        answer = await postJSON(`/api/${kind}`, {robot, budget}, {
          signal: job.controller.signal,
          onRetry: (seconds, attempt) => job === current && progress.note(`server busy, retry ${attempt} in ${seconds} s`),
        });
        if (job !== current) return;
        section.showAnswer(answer, robot);
        progress.running(kind, runningParts(answer));
      }
      remember(cacheKey, answer);
    } catch (error) {
      if (error.name === "AbortError" || job !== current) return;
      const retry = () => {
        current = null;
        request(robot, job.hasDynamics);
      };
      if (answer) section.showPollError(error, retry);  // keep the parts that arrived
      else section.showError(error, retry);
    } finally {
      if (job === current) progress.done(kind);
    }
  }

  function remember(key, answer) {
    cache.delete(key);
    cache.set(key, answer);
    if (cache.size > CACHE_SIZE) cache.delete(cache.keys().next().value);
  }

  function createSection(kind) {
    const title = kind === "kinematics" ? "Kinematics" : "Dynamics";
    const body = h("div", {class: "derivation-body"}, h("p", {class: "placeholder"}, `Deriving the ${kind}…`));
    const toggleAll = (open) => {
      const steps = [...body.querySelectorAll("details.step")];
      for (const step of steps) {
        if (open && !step.open) openedByPage.add(step);
        step.open = open;
      }
      if (open) renderer.enqueue(steps);
    };
    const checkerSlot = h("div", {class: "checker-slot"});
    const partsStatus = h("ul", {class: "part-status", "aria-live": "polite", hidden: true});
    let shownTitles = [];
    let checkerKey = null;
    const element = h("section", {class: "derivation-section", dataset: {kind}},
      h("div", {class: "section-head"},
        h("h3", {}, title),
        h("span", {class: "section-actions", hidden: true},
          h("button", {type: "button", class: "link-button", onclick: () => toggleAll(true)}, "expand all"),
          h("button", {type: "button", class: "link-button", onclick: () => toggleAll(false)}, "collapse all"))),
      body, partsStatus, checkerSlot);
    const section = {
      element,
      /** A staged answer: the steps not shown yet, the status of the parts not complete, the checker. */
      showAnswer(answer, robot) {
        const titles = answer.steps.map((step) => step.title);
        const continues = shownTitles.length > 0 && shownTitles.every((title, i) => titles[i] === title);
        if (!continues) section.showSteps(answer.steps);
        else if (titles.length > shownTitles.length) section.appendSteps(answer.steps.slice(shownTitles.length), shownTitles.length);
        shownTitles = titles;
        showParts(answer.parts ?? []);
        const key = JSON.stringify([checkableResults(kind, answer).map((result) => result.id), answer.status]);
        if (key !== checkerKey) {
          checkerKey = key;
          checkerSlot.replaceChildren(createChecker(kind, answer, robot));
        }
      },
      appendSteps(steps, offset) {
        const total = offset + steps.length;
        const items = steps.map((step, index) => {
          const open = total <= OPEN_ALL_UP_TO || index >= steps.length - OPEN_LAST;
          return stepElement(step, offset + index, open && step.latex.length <= LARGE_LATEX);
        });
        body.append(...items);
        renderer.enqueue(items.filter((item) => item._latex.length <= LARGE_LATEX));
      },
      showPollError(error, retry) {
        const problem = problemOf(error);
        partsStatus.hidden = false;
        partsStatus.append(h("li", {class: "part unfinished", role: "alert"},
          `Asking for the rest failed: ${problem.detail || problem.title || problem.status} `,
          h("button", {type: "button", class: "link-button", onclick: retry}, "try again")));
      },
      showSteps(steps) {
        shownTitles = steps.map((step) => step.title);
        const openAll = steps.length <= OPEN_ALL_UP_TO;
        const items = steps.map((step, index) => {
          const atEnds = openAll || index === 0 || index >= steps.length - OPEN_LAST;
          return stepElement(step, index, atEnds && step.latex.length <= LARGE_LATEX);
        });
        body.replaceChildren(...items);
        element.querySelector(".section-actions").hidden = false;
        renderer.enqueue(items.filter((item) => item._latex.length <= LARGE_LATEX));
        if (!userSelected) select(root.querySelector("details.step"));
      },
      showError(error, retry) {
        checkerSlot.replaceChildren();
        partsStatus.hidden = true;
        shownTitles = [];
        body.replaceChildren(errorElement(error, kind, retry));
      },
    };

    function showParts(parts) {
      const open = parts.filter((part) => part.status !== "complete");
      partsStatus.hidden = !open.length;
      partsStatus.replaceChildren(...open.map((part) => h("li", {class: `part ${part.status}`, dataset: {part: part.name}},
        h("span", {class: "part-name"}, PART_NAMES[part.name] ?? part.name),
        part.status === "running"
          ? h("span", {class: "part-note"}, h("span", {class: "spinner", "aria-hidden": "true"}), " still being derived…")
          : h("span", {class: "part-note"}, ` ${part.status}: ${part.unfinished.join("; ") || "not finished"}`))));
    }

    return section;
  }

  function runningParts(answer) {
    return (answer.parts ?? []).filter((part) => part.status === "running").map((part) => PART_NAMES[part.name] ?? part.name);
  }

  function stepElement(step, index, open) {
    const math = h("div", {class: "step-math"});
    const copy = h("button", {type: "button", class: "copy-latex", title: "Copy this step's LaTeX", "aria-label": `Copy the LaTeX of ${step.title}`}, "Copy LaTeX");
    copy.addEventListener("click", async (event) => {
      event.preventDefault();  // a click in the summary would also toggle the section
      flashLabel(copy, await copyText(step.latex) ? "Copied" : "Copy failed");
    });
    const large = step.latex.length > LARGE_LATEX;
    const details = h("details", {class: "step", open},
      h("summary", {class: "step-title"}, h("span", {class: "step-number"}, String(index + 1)),
        h("span", {class: "step-name"}, prettyTitle(step.title), large ? h("span", {class: "step-size"}, " (long)") : ""), copy),
      math);
    details._latex = step.latex;
    if (open) openedByPage.add(details);
    details.addEventListener("toggle", () => {
      if (!openedByPage.delete(details) && details.open) renderer.renderNow(details);  // opened by the user
      if (details.open && details._rendered) requestAnimationFrame(() => fitter.fit(details));  // measured once shown
    });
    details.addEventListener("click", () => chooseStep(details));
    return details;
  }

  function chooseStep(step) {
    userSelected = true;
    select(step);
  }

  /** The step projector mode shows: the last opened or clicked, else the first. */
  function selectedStep() {
    if (!currentStep?.isConnected) {
      const first = root.querySelector("details.step");
      if (first) select(first);
    }
    return currentStep;
  }

  function select(step) {
    if (!step) return;
    currentStep?.classList.remove("current");
    currentStep = step;
    step.classList.add("current");
  }

  function show(step) {
    step.open = true;
    renderer.renderNow(step);
    chooseStep(step);
    step.scrollIntoView({block: "nearest"});
  }

  return {
    request,
    currentStep: selectedStep,
    /** Move the current step by `offset` (projector ← →), opening and rendering it. */
    moveStep(offset) {
      const steps = [...root.querySelectorAll("details.step")];
      if (!steps.length) return;
      show(steps[Math.min(steps.length - 1, Math.max(0, steps.indexOf(selectedStep()) + offset))]);
    },
    /** The current step as "kinematics:3" (section kind, 0-based index in it): what a room shares. */
    stepKey() {
      const step = userSelected ? currentStep : null;  // the automatic first step is nobody's choice
      if (!step?.isConnected) return null;
      const section = step.closest("section[data-kind]");
      return `${section.dataset.kind}:${[...section.querySelectorAll("details.step")].indexOf(step)}`;
    },
    /** Open and highlight the step a stepKey names; false while that section's steps have not arrived. */
    showStep(key) {
      const [kind, index] = String(key).split(":");
      const step = root.querySelectorAll(`section[data-kind="${CSS.escape(kind)}"] details.step`)[Number(index)];
      if (!step) return false;
      if (step !== currentStep || !userSelected) show(step);
      return true;
    },
  };
}

/**
 * KaTeX for many steps would block the page for a second: render open steps first, in idle slices,
 * and pause while the user is dragging or typing (one formula cannot be split).
 */
function createStepRenderer(rendered) {
  let queue = [];
  let scheduled = false;
  let lastInput = 0;
  const idle = window.requestIdleCallback ?? ((callback) => setTimeout(() => callback({timeRemaining: () => RENDER_BUDGET_MS}), 16));
  document.addEventListener("input", () => { lastInput = performance.now(); }, {capture: true, passive: true});

  function renderNow(step) {
    if (step._rendered) return;
    step._rendered = true;
    const target = step.querySelector(".step-math");
    if (step._latex.length <= LARGE_LATEX) {
      renderDisplay(step._latex, target);
      rendered(step);
      return;
    }
    target.textContent = "Rendering…";  // paint the feedback before the long render
    setTimeout(() => {
      renderDisplay(step._latex, target);
      rendered(step);
    }, 30);
  }

  function work(deadline) {
    scheduled = false;
    if (performance.now() - lastInput < QUIET_MS) {
      setTimeout(schedule, QUIET_MS);
      return;
    }
    const started = performance.now();
    while (queue.length && (deadline.timeRemaining() > 1 || performance.now() - started < 2)) {
      const step = queue.shift();
      if (step.isConnected) renderNow(step);
    }
    queue = queue.filter((step) => step.isConnected);
    if (queue.length) schedule();
  }

  function schedule() {
    if (scheduled) return;
    scheduled = true;
    idle(work, {timeout: 200});
  }

  return {
    renderNow,
    enqueue(steps) {
      queue = [...queue, ...steps.filter((s) => s.open), ...steps.filter((s) => !s.open)];
      schedule();
    },
  };
}

function createProgress(element) {
  const text = element.querySelector(".derive-progress-text");
  let started = 0;
  let timer = null;
  let kinds = [];
  let note = "";
  const parts = {};  // kind → the names of its parts still running, once its first part is there

  function update() {
    const seconds = ((performance.now() - started) / 1000).toFixed(1);
    const named = kinds.map((kind) => (parts[kind]?.length ? `${kind} (${parts[kind].join(", ")})` : kind));
    text.textContent = `deriving ${named.join(" + ")} · ${seconds} s${note ? ` · ${note}` : ""}`;
  }

  return {
    start(pendingKinds) {
      kinds = [...pendingKinds];
      for (const kind of Object.keys(parts)) delete parts[kind];
      note = "";
      started = performance.now();
      element.hidden = false;
      clearInterval(timer);
      timer = setInterval(update, 100);
      update();
    },
    note(message) {
      note = message;
      update();
    },
    running(kind, names) {
      parts[kind] = names;
      if (!names.length) this.done(kind);
      else update();
    },
    done(kind) {
      kinds = kinds.filter((k) => k !== kind);
      if (!kinds.length) this.stop();
    },
    stop() {
      clearInterval(timer);
      element.hidden = true;
    },
  };
}

function errorElement(error, kind, retry) {
  const problem = problemOf(error);
  const headline = {
    504: "The derivation took longer than the server's limit.",
    503: "The server is busy with other derivations and asked to try again later.",
    422: `The server cannot derive the ${kind} of this robot.`,
    0: "The server cannot be reached.",
  }[problem.status] ?? `The ${kind} derivation failed (${problem.status} ${problem.title ?? ""}).`;
  const details = locatedErrors(problem).map((line) => h("li", {}, line));
  return h("div", {class: "derivation-error", role: "alert"},
    h("p", {class: "derivation-error-title"}, headline),
    problem.detail ? h("p", {}, problem.detail) : "",
    details.length ? h("ul", {}, details) : "",
    h("button", {type: "button", class: "button button-small", onclick: retry}, "Try again"));
}

/** "T_0^2" → T₀² as sub/superscript elements; other text as is. */
function prettyTitle(title) {
  const fragment = document.createDocumentFragment();
  const pattern = /\b([A-Za-z]+)_([A-Za-z0-9]+)(?:\^([A-Za-z0-9]+))?/g;
  let last = 0;
  for (const match of title.matchAll(pattern)) {
    fragment.append(title.slice(last, match.index), match[1], h("sub", {}, match[2]));
    if (match[3]) fragment.append(h("sup", {}, match[3]));
    last = match.index + match[0].length;
  }
  fragment.append(title.slice(last));
  return fragment;
}
