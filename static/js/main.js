// Wiring: page state ↔ editor, sliders, session websocket, REST derivations, numbers, banner, projector.

import {getJSON, locatedErrors} from "./api.js";
import {createBanner, createIkInfo} from "./banner.js";
import {createColumnResizer} from "./column-resize.js";
import {createConventionsView} from "./conventions.js";
import {createDerivationPanel} from "./derivation.js";
import {createEditor} from "./dh-editor.js";
import {createExports} from "./exports.js";
import {createIkSolutionsView} from "./ik.js";
import {createLabView} from "./lab.js";
import {copyText, debounce, flashLabel, isTypingTarget} from "./dom.js";
import {createNumbersPanel} from "./numbers.js";
import {createPicker} from "./picker.js";
import {createProjector} from "./projector.js";
import {newRobotSpec, readSaved, saveRobot} from "./saved.js";
import {createRoom} from "./room.js";
import {createProtocol} from "./protocol.js";
import {createPhoneSections} from "./sections.js";
import {createSession} from "./session.js";
import {createSimulationPanel} from "./simulation.js";
import {createSliders} from "./sliders.js";
import {createTabs} from "./tabs.js";
import {createUrdfView} from "./urdf.js";
import {
  DEFAULT_ROBOT, canonicalJSON, createHistory, createPersister, createState, readHash, readStored, robotPayload,
} from "./state.js";
import {createViewer} from "./viewer.js";

const ROBOT_DEBOUNCE_MS = 150;
const NOTICE_MS = 6000;
const $ = (selector) => document.querySelector(selector);

const state = createState();
const pristine = new Map();  // built-in id → its spec as served, to tell an edited draft from the original
let initial = null;          // the state to load at start (URL, localStorage or the default robot)
let adopting = null;         // the load in progress, if any
let loaded = false;          // the initial robot is in state (hello may arrive before)
let lastNumbers = null;      // the latest numbers (or ik) message
let pendingDraft = null;     // a stored draft the server refused, put back over the last good robot once it is accepted

const persister = createPersister(state);
const history = createHistory((size) => { $("#undo").disabled = size === 0; });
const picker = createPicker($("#robot-picker"), $("#robot-description"), {onPick: pickRobot, onNew: newRobot, onSaved: pickSaved});
picker.setSaved(readSaved());
const editor = createEditor($("#dh-editor"), {getSpec: () => state.spec, edit: editSpec});
// a settled value is written to the URL at once, so a reload or a copied link has it
const sliders = createSliders($("#sliders"), {onChange: setJointValue, onCommit: () => persister.flush()});
const derivation = createDerivationPanel($("#derivation"), $("#derive-progress"));
const numbers = createNumbersPanel($("#numbers"));
createExports($("#export-bar"), {getRobot: () => (state.spec || state.base ? robotPayload(state) : null), hasDynamics: () => protocol.robot()?.has_dynamics ?? true});
const banner = createBanner($("#banner"));
const ikInfo = createIkInfo($("#ik-info"));
const projector = createProjector($("#projector"), derivation, {onEnter: () => tabs.show("derivation")});
const viewer = createViewer(
  {iframe: $("#viewer"), placeholder: $("#viewer-placeholder"), frames: $("#show-frames"), ellipsoid: $("#show-ellipsoid")},
  {state, send: (message) => session.send(message), onToggle: () => persister.schedule(), onKey},
);
// the session, the accepted robot, which replies are current; before the session, whose status it hears at once
const protocol = createProtocol((message) => session.send(message), () => ({q: state.q, qd: state.qd, qdd: state.qdd}));
const session = createSession({onMessage: handleMessage, onStatus: showConnection});
const tabs = createTabs($(".tabs"), {onShow: (name) => emit("tab", name)});
const listeners = new Map();  // event → callbacks: "accepted", "numbers", "tab", "message:<type>"

function on(event, callback) {
  if (!listeners.has(event)) listeners.set(event, []);
  listeners.get(event).push(callback);
}

function emit(event, ...values) {
  for (const callback of listeners.get(event) ?? []) callback(...values);
  return listeners.has(event);
}

/**
 * What the views beyond the editor (room, simulation, lab, conventions) may use: the state, the accepted robot,
 * events, and the two ways to change what is shown — load a robot, or set joint values as a slider would.
 */
const page = {
  state,
  derivation,
  tabs,
  robot: () => protocol.robot(),
  /** The robot the server accepted, as the page sent it (a built-in id or a spec); null while none is. */
  robotPayload: () => protocol.robotPayload(),
  /** accepted(robot, payload) after the server accepts a robot; numbers(message); ik(message) after a 3D drag; tab(name); message:<type>(message). */
  on,
  /** Show a robot as if loaded from a link: {base} for a built-in, {spec} for a draft, with optional q, qd, qdd. */
  load: (source) => load(source),
  /** Move the joints as the sliders would (values are clipped to the limits): the 3D view and the numbers follow. */
  setJointValues(values) {
    const accepted = protocol.robot();
    if (!accepted) return false;
    for (const kind of ["q", "qd", "qdd"]) {
      if (!values[kind]) continue;
      state[kind] = accepted.joints.map(({limits: [low, high]}, i) => {
        const value = values[kind][i] ?? state[kind][i] ?? 0;
        return kind === "q" ? Math.min(high, Math.max(low, value)) : value;
      });
    }
    sliders.setValues(state);
    persister.schedule();
    protocol.scheduleState();
    return true;
  },
  /**
   * Show a room's state that the server has evaluated for every follower ({q, evaluated}: the numbers message
   * this page's own session would have sent): sliders, numbers and banner as a state of its own would.
   */
  showFollowed({q, evaluated}) {
    const accepted = protocol.robot();
    if (!accepted) return false;
    protocol.stale();  // replies to this page's own earlier states are stale now
    state.q = accepted.joints.map(({limits: [low, high]}, i) => Math.min(high, Math.max(low, q?.[i] ?? state.q[i] ?? 0)));
    sliders.setValues(state);
    persister.schedule();
    showNumbers({...evaluated, q: state.q.slice()});
    return true;
  },
  /** The id of the page session (null while disconnected): a room's join names it, see room.js. */
  sid: () => protocol.sid(),
  /** Set the 3D view options ({frames, ellipsoid}) as the toggles would. */
  setView(view) {
    state.view = {...state.view, ...view};
    viewer.syncToggles();
    viewer.sendView();
    persister.schedule();
  },
  send: (message) => session.send(message),
  showNotice: (text) => showNotice(text),
};
const sendRobotSoon = debounce(sendRobot, ROBOT_DEBOUNCE_MS);

// ---- loading ----

function start() {
  loadRobotList();
  const linked = readHash(location.hash);
  const stored = readStored();
  initial = linked ?? stored ?? {base: DEFAULT_ROBOT};
  // a reload while a cell is bad: show the last robot the server accepted, then the draft over it (Undo goes back)
  const good = stored?.lastGood;
  if (good && (!linked || draftKey(linked) === draftKey(stored)) && draftKey(good) !== draftKey(stored)) {
    pendingDraft = {base: stored.base, spec: stored.spec};
    initial = {...stored, base: good.base, spec: good.modified ? good.spec : null};
  }
  load(initial);
}

/** What identifies a draft: the built-in's id while unmodified, else the spec. */
function draftKey({base, spec, modified}) {
  return modified || !base ? `spec:${canonicalJSON(spec)}` : `robot:${base}`;
}

/**
 * One load at a time; a load asked for meanwhile (a room's robot while the page's own is loading) runs next.
 * A failed first load (server down) is retried on the next hello.
 */
let queuedSource = null;
function load(source) {
  if (adopting) {
    queuedSource = source;
    return adopting;
  }
  adopting = adopt(source).finally(() => {
    adopting = null;
    const next = queuedSource;
    queuedSource = null;
    if (next) load(next);
  });
  return adopting;
}

async function loadRobotList() {
  try {
    picker.setRobots(await getJSON("/api/robots"));
    picker.show(state);
  } catch (error) {
    picker.showFailure(`The list of built-in robots could not be loaded: ${error.message}`);
  }
}

/** Take over a state from the URL or localStorage; an unknown built-in falls back to the default robot. */
async function adopt(source) {
  protocol.forgetRobot();  // the draft and q are being replaced: no states, and nothing for the views, until accepted
  state.base = source.base ?? null;
  state.spec = source.spec ?? null;
  state.q = source.q ?? [];
  state.qd = source.qd ?? [];
  state.qdd = source.qdd ?? [];
  if (source.view) {
    state.view = source.view;
    viewer.syncToggles();
    viewer.sendView();
  }
  if (state.base) {
    try {
      const spec = await builtinSpec(state.base);
      state.spec ??= structuredClone(spec);
    } catch (error) {
      if (!state.spec && error.status === 404 && state.base !== DEFAULT_ROBOT) {
        showNotice(`${error.message}; showing ${DEFAULT_ROBOT} instead`);
        return adopt({base: DEFAULT_ROBOT});
      }
      if (!state.spec) {
        showNotice(`The robot could not be loaded: ${error.message}`);
        return;
      }
      state.base = null;  // keep the linked spec; it is simply no longer compared with the built-in
    }
  }
  loaded = true;
  draftReplaced();
  sendRobot();
}

async function builtinSpec(id) {
  if (!pristine.has(id)) pristine.set(id, await getJSON(`/api/robots/${encodeURIComponent(id)}`));
  return pristine.get(id);
}

// ---- editing ----

function editSpec(field, apply) {
  history.record(state, field);
  apply(state.spec);
  draftChanged();
  sendRobotSoon();
}

async function pickRobot(id) {
  keepDraft();
  // at once, before the spec arrives: no states for the old robot meanwhile; the new one starts at its home
  protocol.forgetRobot();
  sliders.clear("Loading the robot…");
  try {
    const spec = await builtinSpec(id);
    history.record(state);
    Object.assign(state, {base: id, spec: structuredClone(spec), q: [], qd: [], qdd: []});
  } catch (error) {
    showNotice(error.message);
    picker.show(state);
    sendRobot();  // the server re-accepts the current robot, which brings its sliders back
    return;
  }
  draftReplaced();
  sendRobot();
}

/** "New robot": one revolute joint with zero cells and nothing inherited from the robot shown before. */
function newRobot() {
  replaceDraft(null, newRobotSpec());
}

/** A robot from the student's list of their own (saved.js). */
function pickSaved(entry) {
  replaceDraft(entry.base, entry.spec);
}

function replaceDraft(base, spec) {
  keepDraft();
  protocol.forgetRobot();
  sliders.clear("Loading the robot…");
  history.record(state);
  Object.assign(state, {base, spec: structuredClone(spec), q: [], qd: [], qdd: []});
  draftReplaced();
  sendRobot();
}

/** A hand-typed robot is put in the list of the student's own before another replaces it. */
function keepDraft() {
  if (!state.spec || !state.modified || canonicalJSON(state.spec) === canonicalJSON(newRobotSpec())) return;
  picker.setSaved(saveRobot(state.base, state.spec));
}

function undo() {
  const snapshot = history.pop();
  if (!snapshot) return;
  Object.assign(state, snapshot);
  draftReplaced();
  sendRobotSoon();
}

/** After the whole draft was replaced (load, pick, undo): rebuild the editor. */
function draftReplaced() {
  editor.render();
  draftChanged();
}

function draftChanged() {
  const original = pristine.get(state.base);
  state.modified = !original || canonicalJSON(original) !== canonicalJSON(state.spec);
  picker.show(state);
  persister.schedule();
}

// ---- session ----

function handleMessage(message) {
  switch (message.type) {
    case "hello": return onHello(message);
    case "robot": return onRobot(message);
    case "problem": return onProblem(message);
    case "numbers": return onNumbers(message);
    case "ik": return onIk(message);
    case "viewer": return viewer.viewerStatus(message.connected);
    default: if (!emit(`message:${message.type}`, message)) console.warn("dhlab: unknown session message", message.type);
  }
}

/** A new session (first connect or reconnect): it knows nothing yet, so send robot, view and (on reply) state. */
function onHello(message) {
  protocol.hello(message);  // the new session has no robot until it accepts ours again
  viewer.connect(message);
  viewer.sendView();
  if (loaded) sendRobot();
  else if (!adopting) load(initial);
  emit("hello", message);
}

function sendRobot() {
  sendRobotSoon.cancel();
  if (!loaded) return;  // the protocol sends nothing before a hello either: both send again after the next one
  protocol.sendRobot(robotPayload(state), {base: state.base, spec: state.spec, modified: state.modified});
}

function onRobot(message) {
  const accepted = protocol.robotAccepted(message);
  if (!accepted) return;  // a reply to an edit since superseded
  const {robot, payload, draft} = accepted;
  editor.showErrors([]);
  fitJointValues(robot);
  sliders.setJoints(robot.joints, robot.has_dynamics, state);
  protocol.sendState();
  derivation.request(payload, robot.has_dynamics);
  emit("accepted", robot, payload);
  state.lastGood = draft;
  persister.schedule();
  if (pendingDraft) restorePendingDraft();
}

function restorePendingDraft() {
  const draft = pendingDraft;
  pendingDraft = null;
  history.record(state);
  Object.assign(state, draft);
  draftReplaced();
  sendRobot();
}

function onProblem({request, problem}) {
  const about = protocol.problemAbout(request);
  if (about === "robot") {
    editor.showErrors(problem.errors?.length ? problem.errors : [{loc: [], msg: problem.detail ?? problem.title}]);
  } else if (about === "current") {
    showNotice(problemText(problem));  // a bad state or view message
  }
}

/**
 * A reply to a state for the current robot is shown. A refresh (the server has just named the robot's
 * singular sets) carries the seq of the last state the server evaluated, so it is judged the same way.
 */
function onNumbers(message) {
  if (message.seq === null || message.seq === undefined) protocol.sendState();  // no state of ours evaluated yet
  else if (protocol.isCurrent(message.seq)) showNumbers(message);
}

function onIk(message) {
  protocol.stale();  // replies to states sent before the drag are stale now
  state.q = message.q.slice();
  sliders.setValues(state);
  showNumbers(message);
  ikInfo.show(message.ik);
  persister.schedule();
  emit("ik", message);
}

function showNumbers(message) {
  // the q these numbers are for: an ik message carries it, a numbers message answers the state with its seq
  message.q ??= protocol.sentQ(message.seq);
  lastNumbers = message;
  emit("numbers", message);
  numbers.render(message.numbers);
  banner.render(message.singularity, message.severity);
  if (!protocol.robot()) return;
  document.body.dataset.ready = "1";
  viewer.release();
}

/** Joint values follow the accepted robot: one per joint, inside its limits; new joints start at its home. */
function fitJointValues({joints, home}) {
  state.q = joints.map(({limits: [low, high]}, i) => {
    const value = state.q[i] ?? home?.[i] ?? homeValue(low, high);
    return Math.min(high, Math.max(low, value));
  });
  state.qd = joints.map((_, i) => state.qd[i] ?? 0);
  state.qdd = joints.map((_, i) => state.qdd[i] ?? 0);
  persister.schedule();
}

/** Without the server's home: 0 when the range allows it, else the middle of the range. */
function homeValue(low, high) {
  return low <= 0 && 0 <= high ? 0 : (low + high) / 2;
}

function setJointValue(kind, index, value) {
  state[kind][index] = value;
  persister.schedule();
  protocol.scheduleState();
}

// ---- notices ----

function showConnection(status) {
  const element = $("#connection");
  element.dataset.status = status;
  element.textContent = {open: "live", connecting: "connecting…", reconnecting: "reconnecting…"}[status];
  if (status === "open") return;
  protocol.disconnected();
  viewer.disconnected();
}

let noticeTimer = null;
function showNotice(text) {
  const element = $("#session-notice");
  element.textContent = text;
  element.hidden = false;
  clearTimeout(noticeTimer);
  noticeTimer = setTimeout(() => { element.hidden = true; }, NOTICE_MS);
}

function problemText(problem) {
  const located = locatedErrors(problem);
  return located.length ? located.join("; ") : problem.detail ?? problem.title;
}

// ---- page-wide controls ----

/** The page's shortcuts; true when the key was one (also called for keys pressed in the 3D view's frame). */
function onKey(event) {
  if (event.key === "Escape" && projector.active()) {
    projector.leave();
    return true;
  }
  if (isTypingTarget(event.target) || event.altKey) return false;
  if ((event.ctrlKey || event.metaKey) && !event.shiftKey && event.key.toLowerCase() === "z") {
    undo();
  } else if (!event.ctrlKey && !event.metaKey && event.key.toLowerCase() === "p") {
    if (!event.repeat) projector.toggle();
  } else if (!projector.handleKey(event.key)) {
    return false;
  }
  event.preventDefault();
  return true;
}

async function copyLink(event) {
  const button = event.currentTarget;  // gone from the event once it has been dispatched
  persister.flush();
  flashLabel(button, await copyText(location.href) ? "Link copied" : "Copy failed");
}

document.addEventListener("keydown", onKey);
window.addEventListener("pagehide", () => persister.flush());
$("#undo").addEventListener("click", undo);
$("#copy-link").addEventListener("click", copyLink);
window.addEventListener("hashchange", () => {
  const source = readHash(location.hash);
  if (source) load(source);
});

// for tests and the curious: the live session, the state and the latest numbers
window.dhlab = {
  get sid() { return protocol.sid(); },
  state,
  get lastNumbers() { return lastNumbers; },
  get robot() { return protocol.robot(); },  // the server's description of the robot it accepted last
  send: (message) => session.send(message),
  page,
};

createPhoneSections(document.querySelectorAll("[data-phone-section]"));
window.dhlab.derivationColumn = createColumnResizer($(".layout"), $(".column-left"), $(".column-right"));

// ---- views built on the page API (one line each) ----
window.dhlab.lab = createLabView($("#view-lab"), page);
window.dhlab.conventions = createConventionsView($("#view-conventions"), page);
window.dhlab.urdf = createUrdfView($("#view-urdf"), page);
window.dhlab.room = createRoom({controls: $("#room-controls"), bar: $("#room-bar")}, page);
window.dhlab.simulation = createSimulationPanel($("#simulation"), page);
window.dhlab.ik = createIkSolutionsView({toggle: $("#show-ik-solutions"), panel: $("#ik-solutions")}, page);

start();
