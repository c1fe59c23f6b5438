// The singularity banner (from `numbers` messages) and the inverse-kinematics note (from `ik` messages).

import {h} from "./dom.js";
import {formatBrief} from "./format.js";
import {renderInline} from "./math.js";

const RED_BELOW_DEGREES = 1;
const RED_SEVERITY = 0.9;  // for distances not in degrees (a prismatic joint's metres)
const IK_HIDE_MS = 3000;

export function createBanner(element) {
  const title = h("strong", {class: "banner-title"});
  const description = h("span", {class: "banner-description"});
  const factor = h("span", {class: "banner-factor"});
  const value = h("span", {class: "banner-value"});
  const distance = h("span", {class: "banner-distance"});
  element.replaceChildren(h("span", {class: "banner-icon", "aria-hidden": "true"}, "⚠"),
    h("span", {class: "banner-text"}, title, ": ", description, " — ", factor, value, ", ", distance));
  let factorLatex = null;

  return {
    /** Text nodes change on every message; the KaTeX factor only when the singular set does. */
    render(singularity, severity) {
      element.hidden = !singularity;
      if (!singularity) return;
      if (singularity.factor_latex !== factorLatex) {
        factorLatex = singularity.factor_latex;
        renderInline(factorLatex ?? "", factor);
      }
      setText(title, singularity.title);
      setText(description, singularity.description);
      setText(value, ` = ${formatBrief(singularity.factor_value)} ≈ 0`);
      const unit = singularity.distance_unit ?? "";
      const amount = unit === "°" ? singularity.distance.toFixed(1) : `${formatBrief(singularity.distance)} `;
      setText(distance, `${amount}${unit} from the singular set`);
      const critical = unit === "°" ? singularity.distance < RED_BELOW_DEGREES : (severity ?? 0) >= RED_SEVERITY;
      element.classList.toggle("critical", critical);
    },
  };
}

export function createIkInfo(element) {
  let timer = null;
  return {
    show(ik) {
      const parts = [`plain inverse would need ‖q̇‖ = ${formatBrief(ik.plain_speed)} rad/s per unit tool speed; damped: ${formatBrief(ik.damped_speed)}`];
      if (ik.stalled) parts.push("stalled near a singularity");
      element.replaceChildren(...parts.map((text, i) => h("span", {class: i ? "ik-stalled" : ""}, text)));
      element.hidden = false;
      clearTimeout(timer);
      timer = setTimeout(() => { element.hidden = true; }, IK_HIDE_MS);
    },
  };
}

function setText(element, text) {
  if (element.textContent !== text) element.textContent = text;
}
