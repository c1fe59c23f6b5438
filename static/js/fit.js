// Steps wider than the derivation column are laid out to fit it (issue 20): the page measures each rendered step, and
// one that overflows is sent to POST /api/layout with the share of its width the column holds; the server breaks it
// with the exports' rules (app/export/layout.py: long sums in aligned lines, a too-wide matrix entry by entry, the
// singular sets' descriptions as prose that wraps) and the page renders the blocks instead. A resized column lays
// the steps out again; one that fits as it is goes back to the single display.

import {postJSON} from "./api.js";
import {h} from "./dom.js";
import {renderDisplay, renderInline} from "./math.js";

const BATCH_MS = 40;
const BATCH_CHARS = 40000;  // the body stays under the server's 64 KiB limit
const BATCH_STEPS = 200;
const MARGIN = 0.96;        // KaTeX's widths are not the layout's character counts: a little room
const RETRIES = 2;

/**
 * ``mathOf(step)`` is the step's .step-math element; ``step._latex`` its LaTeX. ``fit(step)`` after a step is
 * rendered (or opened), ``refit(steps)`` after the column changed width.
 */
export function createStepFitter() {
  let queue = [];
  let timer = null;

  function mathOf(step) {
    return step.querySelector(".step-math");
  }

  /** The width the column gives the math, in pixels (its content box). */
  function available(target) {
    const style = getComputedStyle(target);
    return target.clientWidth - parseFloat(style.paddingLeft) - parseFloat(style.paddingRight);
  }

  function contentWidth(target) {
    const style = getComputedStyle(target);
    return target.scrollWidth - parseFloat(style.paddingLeft) - parseFloat(style.paddingRight);
  }

  function overflows(target) {
    return target.scrollWidth > target.clientWidth + 1;
  }

  /** A rendered, open step: laid out when it overflows (its natural width is measured on the single display). */
  function fit(step) {
    const target = mathOf(step);
    if (!step.open || !step._rendered || !target || target.clientWidth === 0) return;
    if (!step._natural && target.firstElementChild?.classList.contains("katex-display")) {
      step._natural = contentWidth(target);
    }
    if (step._laidOutFor && Math.abs(step._laidOutFor - available(target)) < 2) return;
    step._tries = 0;
    step._tighter = null;
    if (!step._laidOutFor && !overflows(target)) return;
    if (step._natural && available(target) >= step._natural) {  // the column grew: the single display fits again
      if (step._laidOutFor) restore(step);
      return;
    }
    enqueue(step);
  }

  function restore(step) {
    step._laidOutFor = null;
    delete step.dataset.laidOut;
    renderDisplay(step._latex, mathOf(step));
  }

  function enqueue(step) {
    if (!queue.includes(step)) queue.push(step);
    clearTimeout(timer);
    timer = setTimeout(send, BATCH_MS);
  }

  async function send() {
    const steps = queue.filter((step) => step.isConnected && step._natural);
    queue = [];
    while (steps.length) {
      const batch = [];
      let chars = 0;
      while (steps.length && batch.length < BATCH_STEPS && (!batch.length || chars + steps[0]._latex.length <= BATCH_CHARS)) {
        const step = steps.shift();
        chars += step._latex.length;
        batch.push(step);
      }
      await layOut(batch);
    }
  }

  async function layOut(batch) {
    const widths = batch.map((step) => available(mathOf(step)));
    const fits = batch.map((step, i) => step._tighter ?? Math.max(0.01, Math.min(1, MARGIN * widths[i] / step._natural)));
    const items = batch.map((step, i) => ({latex: step._latex, fit: fits[i]}));
    let answer;
    try {
      answer = await postJSON("/api/layout", {steps: items});
    } catch {
      return;  // the single display stays, scrollable as before
    }
    batch.forEach((step, i) => {
      if (!step.isConnected) return;
      const target = mathOf(step);
      showBlocks(target, answer.steps[i]);
      step._laidOutFor = widths[i];
      step.dataset.laidOut = "true";
      // the character counts are rough: a line still too wide is laid out once or twice more, tighter by its excess
      const tries = step._tries ?? 0;
      if (overflows(target) && tries < RETRIES) {
        step._tries = tries + 1;
        step._tighter = Math.max(0.01, fits[i] * MARGIN * widths[i] / contentWidth(target));
        enqueue(step);
      } else {
        step._tries = 0;
        step._tighter = null;
      }
    });
  }

  return {
    fit,
    /** The column changed width: every open, rendered step is measured again. */
    refit(steps) {
      for (const step of steps) fit(step);
    },
  };
}

/** Blocks as the server gives them: {math} one display each, {prose: [[kind, text]]} a paragraph that wraps. */
function showBlocks(target, blocks) {
  target.replaceChildren(...blocks.map((block) => {
    if (block.math !== undefined) {
      const line = h("div", {class: "step-line"});
      renderDisplay(block.math, line);
      return line;
    }
    return h("p", {class: "step-prose"}, block.prose.map(([kind, text]) => {
      if (kind === "text") return text;
      const span = h("span", {class: "step-inline"});
      renderInline(text, span);
      return span;
    }));
  }));
}
