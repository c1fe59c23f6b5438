// REST calls. Failures become ProblemError carrying the server's RFC 9457 problem document.

import {sleep} from "./dom.js";

const MAX_BUSY_RETRIES = 2;

export class ProblemError extends Error {
  constructor(problem) {
    super(problem.detail || problem.title || `HTTP ${problem.status}`);
    this.problem = problem;
    this.status = problem.status;
  }
}

/** The RFC 9457 problem behind a failed call; any other error as a problem with status 0. */
export function problemOf(error) {
  return error.problem ?? {status: 0, detail: String(error.message ?? error)};
}

/** A problem's located errors as "loc.path: message" lines. */
export function locatedErrors(problem) {
  return (problem.errors ?? []).map((error) => `${(error.loc ?? []).join(".")}: ${error.msg}`);
}

export async function getJSON(path, {signal} = {}) {
  const response = await fetchOrProblem(path, {signal});
  if (!response.ok) throw new ProblemError(await readProblem(response));
  return response.json();
}

/**
 * POST JSON. A 503 (derivation queue full) is retried after its Retry-After, at most twice;
 * onRetry(seconds, attempt) lets the caller say so.
 */
export async function postJSON(path, body, {signal, onRetry} = {}) {
  const response = await fetchRetryingWhenBusy(path, jsonPost(body, signal), {signal, onRetry});
  return response.json();
}

/**
 * A file the server sends (an export): GET, or POST with a JSON body; the same 503 retries as postJSON.
 * Gives {text, type, filename} (filename from Content-Disposition, else `fallbackName`).
 */
export async function fetchFile(path, {body, signal, onRetry, fallbackName = "download"} = {}) {
  const options = body === undefined ? {signal} : jsonPost(body, signal);
  const response = await fetchRetryingWhenBusy(path, options, {signal, onRetry});
  const disposition = response.headers.get("content-disposition") ?? "";
  const filename = /filename="?([^";]+)"?/.exec(disposition)?.[1] ?? fallbackName;
  return {text: await response.text(), type: response.headers.get("content-type") ?? "text/plain", filename};
}

function jsonPost(body, signal) {
  return {method: "POST", headers: {"content-type": "application/json"}, body: JSON.stringify(body), signal};
}

/** The successful response; a 503 (busy) is retried after its Retry-After up to MAX_BUSY_RETRIES times. */
async function fetchRetryingWhenBusy(path, options, {signal, onRetry}) {
  for (let attempt = 1; ; attempt += 1) {
    const response = await fetchOrProblem(path, options);
    if (response.ok) return response;
    if (response.status === 503 && attempt <= MAX_BUSY_RETRIES) {
      const seconds = retryAfterSeconds(response);
      onRetry?.(seconds, attempt);
      await sleep(seconds * 1000, signal);
      continue;
    }
    throw new ProblemError(await readProblem(response));
  }
}

async function fetchOrProblem(path, options) {
  try {
    return await fetch(path, options);
  } catch (error) {
    if (error.name === "AbortError") throw error;
    throw new ProblemError({status: 0, title: "Network error", detail: "the server cannot be reached"});
  }
}

async function readProblem(response) {
  const text = await response.text();
  try {
    const problem = JSON.parse(text);
    return {status: response.status, title: response.statusText, ...problem};
  } catch {
    return {status: response.status, title: response.statusText || `HTTP ${response.status}`, detail: text.slice(0, 300)};
  }
}

function retryAfterSeconds(response) {
  const seconds = Number(response.headers.get("Retry-After"));
  return Number.isFinite(seconds) && seconds > 0 ? Math.min(seconds, 30) : 2;
}
