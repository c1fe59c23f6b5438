// Downloads: the derivation as LaTeX or Markdown, the code as Python or C (GET /api/robots/{id}/export for an
// unmodified built-in, else POST /api/export with the spec). C comes as two files: both are offered as links.

import {fetchFile} from "./api.js";
import {h} from "./dom.js";

const FORMATS = [
  {format: "tex", label: "LaTeX", title: "Download the derivation as a LaTeX document"},
  {format: "md", label: "Markdown", title: "Download the derivation as Markdown"},
  {format: "python", label: "Python", title: "Download Python (numpy) code for the results"},
  {format: "c", label: "C", title: "Download C99 code for the results (a header and a source file)"},
];

export function createExports(root, {getRobot, hasDynamics}) {
  const status = h("span", {class: "export-status", role: "status", "aria-live": "polite"});
  const files = h("span", {class: "export-files"});
  const dynamics = h("input", {type: "checkbox", id: "export-dynamics", checked: true});
  const buttons = FORMATS.map(({format, label, title}) => h("button", {
    type: "button", class: "button button-small export-button", dataset: {format}, title,
    onclick: () => download(format),
  }, label));
  const spinner = h("span", {class: "spinner", "aria-hidden": "true", hidden: true});
  root.replaceChildren(
    h("span", {class: "export-label"}, "Download"), ...buttons,
    h("label", {class: "export-option", title: "Include the dynamics (when the robot has links)"}, dynamics, " dynamics"),
    spinner, status, files);
  let controller = null;

  async function download(format) {
    const robot = getRobot();
    if (!robot) return;
    controller?.abort();
    controller = new AbortController();
    const job = controller;
    const withDynamics = dynamics.checked && hasDynamics();
    const label = FORMATS.find((f) => f.format === format).label;
    spinner.hidden = false;
    files.replaceChildren();
    status.className = "export-status";
    status.textContent = `preparing ${label}…`;
    try {
      const file = typeof robot === "string"
        ? await fetchFile(`/api/robots/${encodeURIComponent(robot)}/export?format=${format}${withDynamics ? "" : "&dynamics=false"}`,
          {signal: job.signal, onRetry: (s) => { status.textContent = `server busy, retrying in ${s} s…`; }})
        : await fetchFile("/api/export", {body: {robot, format, dynamics: withDynamics}, signal: job.signal,
          onRetry: (s) => { status.textContent = `server busy, retrying in ${s} s…`; }});
      if (job !== controller) return;
      if (format === "c") {
        const sources = JSON.parse(file.text);
        status.textContent = "C sources:";
        files.replaceChildren(
          fileLink(sources.header, sources.header_filename, "text/x-c"),
          fileLink(sources.source, sources.source_filename, "text/x-c"));
      } else {
        status.textContent = "";
        save(file.text, file.filename, file.type);
      }
    } catch (error) {
      if (error.name === "AbortError" || job !== controller) return;
      status.className = "export-status export-error";
      const problem = error.problem ?? {};
      const headline = {504: "took longer than the server's limit", 503: "the server is busy", 0: "the server cannot be reached"}[problem.status];
      status.textContent = `${label} export failed: ${headline ? `${headline}. ` : ""}${error.message}`;
    } finally {
      if (job === controller) spinner.hidden = true;
    }
  }
}

function fileLink(text, filename, type) {
  const url = URL.createObjectURL(new Blob([text], {type}));
  return h("a", {class: "export-file", href: url, download: filename}, filename);
}

function save(text, filename, type) {
  const url = URL.createObjectURL(new Blob([text], {type}));
  const link = h("a", {href: url, download: filename, class: "offscreen"});
  document.body.append(link);
  link.click();
  link.remove();
  setTimeout(() => URL.revokeObjectURL(url), 60_000);
}
