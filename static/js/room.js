// Classroom rooms on the page (docs/rooms.md): an instructor starts a room and gets a code, a join URL
// and a QR code; students open /?room=CODE and their pages follow the room's state (robot, q, derivation step,
// camera, view). A following page names its page session when it joins: the server then evaluates each room state
// once for all its followers (the state comes with its `evaluated` numbers) and the 3D view shows the room's shared
// scene. A student can step out (the room's states are kept, not applied; the page's own session and scene take
// over where the room was) and step back in; the instructor can hand control to one student and take it back.

import {ProblemError, getJSON, postJSON} from "./api.js";
import {reconnectDelay} from "./backoff.js";
import {h} from "./dom.js";
import {createJoinCard, renderEndedBar, renderRoomBar, renderStartForm} from "./room-bar.js";
import {PHONE} from "./sections.js";
import {wsScheme} from "./session.js";
import {canonicalJSON} from "./state.js";

const STORAGE_KEY = "dhlab.room.v1";  // sessionStorage: {code, token} of the room this tab instructs
const NAME_KEY = "dhlab.name";        // localStorage: the name a student joins rooms with
// a follower's own controls: inert while the room drives them (a move there would go nowhere)
const LOCKED = [".panel-robot", ".panel-joints .sliders", ".panel-dh .dh-editor", "#undo", ".view-toggles", ".panel-simulation"];
const SEND_INTERVAL_MS = 33;           // a driver's changes go to the room at most ~30 times a second
const CAMERA_QUIET_MS = 400;           // after applying a camera, this tab's own camera reports are its echo
const ENDED_TEXT = {
  expired: "The room has ended: it reached its time limit.",
  idle: "The room has ended: the instructor was away too long.",
  closed: "The instructor has ended the room.",
  restart: "The room has ended: the server restarted.",
  error: "The room has ended after a server error.",
  gone: "This room has ended (or the server restarted since it was started).",
};

export function createRoom({controls, bar}, page) {
  const query = new URLSearchParams(location.search);
  let room = null;         // {code, role, token?, title, join_url}
  let socket = null;
  let me = null;           // this socket's member id (from welcome)
  let myName = null;
  let delegate = null;     // {id, name} of the student who may drive, or null
  let following = true;    // a student applies the room's states (stepped out: kept, not applied)
  let latest = null;       // the room's latest merged state (robot filled in from robotByRev)
  const robotByRev = new Map();
  let shared = {};         // what this tab last sent or applied: its own changes are what differs from it
  let pendingStep = null;  // a step to highlight once its derivation section has arrived
  let pendingQ = null;     // joint values waiting for the room's robot to be accepted
  let pendingEvaluated = null;  // the server's numbers for pendingQ, if it evaluated the state for followers
  let joinedWith = null;   // the page session id the room socket joined with
  let cameraQuietUntil = 0;
  let sendTimer = null;
  let attempts = 0;
  let members = null;
  let ended = null;
  let endedAs = null;      // the role this tab had in the room that ended (a student's page offers no Start room)
  let confirmingEnd = false;

  const startButton = h("button", {type: "button", class: "button", id: "room-start", title: "Start a room that students follow"}, "Start room");
  startButton.addEventListener("click", showStartForm);
  controls.replaceChildren(startButton);
  // on a phone the bar sits over the bottom of the page: the page leaves room for it
  new ResizeObserver(() => document.body.style.setProperty("--room-bar-height", `${bar.offsetHeight}px`)).observe(bar);

  const lockNote = h("p", {class: "follow-lock", id: "follow-lock", role: "note", hidden: true},
    h("span", {}, "Following the room: moves here are not shared."),
    h("button", {type: "button", class: "button button-small", id: "room-lock-step-out", onclick: () => setFollowing(false)}, "Step out to explore"));
  document.querySelector(".panel-joints .panel-head")?.after(lockNote);

  const drives = () => room && (room.role === "instructor" || (delegate?.id === me && following));
  const applies = () => room && (room.role === "instructor" || following);

  // ---- starting and joining ----

  /** Start room asks for a title (optional) in the bar first. */
  function showStartForm() {
    startButton.disabled = true;
    ended = null;
    renderStartForm(bar, {start: startRoom, cancel: () => {
      startButton.disabled = false;
      bar.hidden = true;
      bar.replaceChildren();
    }});
  }

  async function startRoom(title) {
    bar.querySelector("#room-start-confirm")?.setAttribute("disabled", "");
    try {
      const created = await postJSON("/api/rooms", title ? {title} : {});
      sessionStorage.setItem(STORAGE_KEY, JSON.stringify({code: created.code, token: created.token}));
      enter({code: created.code, role: "instructor", token: created.token, title: created.title, join_url: created.join_url});
      showCard(true);
    } catch (error) {
      page.showNotice(`The room could not be started: ${error.message}`);
      bar.querySelector("#room-start-confirm")?.removeAttribute("disabled");
    }
  }

  async function joinAsStudent(code) {
    try {
      const info = await getJSON(`/api/rooms/${encodeURIComponent(code)}`);
      enter({code: info.code, role: "student", title: info.title, join_url: info.join_url});
    } catch (error) {
      if (error instanceof ProblemError && error.status === 404) showEnded("gone", code);
      else page.showNotice(`The room could not be joined: ${error.message}`);
    }
  }

  function enter(details) {
    room = details;
    ended = null;
    confirmingEnd = false;
    controls.hidden = true;
    document.body.dataset.room = room.role;
    connect();
    render();
  }

  function connect() {
    socket = new WebSocket(`${wsScheme()}${location.host}/ws/room/${encodeURIComponent(room.code)}`);
    socket.addEventListener("open", () => {
      attempts = 0;
      socket.send(JSON.stringify(room.role === "instructor" ? {type: "join", role: "instructor", token: room.token} : studentJoin()));
    });
    socket.addEventListener("message", (event) => receive(JSON.parse(event.data)));
    socket.addEventListener("close", (event) => closed(event.code));
  }

  function studentJoin() {
    const name = (query.get("name") ?? localStorage.getItem(NAME_KEY) ?? "").trim();
    joinedWith = page.sid();
    const join = {type: "join", role: "student", ...(name ? {name} : {})};
    return joinedWith ? {...join, session: joinedWith} : join;
  }

  // a new page session (first hello, or after a reconnect): join again naming it, so the room evaluates for it
  page.on("hello", ({sid}) => {
    if (room?.role === "student" && socket?.readyState === WebSocket.OPEN && sid !== joinedWith) socket.close(4000);
  });

  /** A new name takes a new join (the protocol names members when they join). */
  function rename(name) {
    query.delete("name");
    if (name.trim()) localStorage.setItem(NAME_KEY, name.trim());
    else localStorage.removeItem(NAME_KEY);
    socket?.close(4000);  // not a code that ends the room: closed() reconnects at once
  }

  function closed(code) {
    socket = null;
    clearTimeout(sendTimer);
    sendTimer = null;
    if (ended || !room) return;
    if (code === 4404) return showEnded("gone");
    if (code === 4403) return showEnded("error", null, "The instructor token was refused.");
    if (code === 1000) return;  // after an ended message, already shown
    setTimeout(connect, code === 4000 ? 0 : reconnectDelay(attempts++));  // a network blip or restart: try again
    render("reconnecting…");
  }

  function leave() {
    if (room?.role === "instructor") sessionStorage.removeItem(STORAGE_KEY);
    const open = socket;
    room = null;
    socket = null;
    open?.close(1000);
    delete document.body.dataset.room;
    controls.hidden = false;
    startButton.disabled = false;
    showCard(false);
    render();
  }

  /** A follower's own controls are greyed and inert, with a note: the room drives them. */
  function lockControls() {
    const locked = Boolean(room) && room.role === "student" && following && delegate?.id !== me;
    if (locked) document.body.dataset.follow = "on";
    else delete document.body.dataset.follow;
    for (const element of document.querySelectorAll(LOCKED.join(","))) element.inert = locked;
    lockNote.hidden = !locked;
  }

  // ---- the room's messages ----

  function receive(message) {
    switch (message.type) {
      case "welcome":
        me = message.member;
        myName = message.name;
        delegate = message.delegate ? {id: message.delegate, name: message.delegate_name} : null;
        room.title = message.title;
        if (drives() && room.role === "instructor" && latest === null) scheduleSend();
        return render();
      case "state": return onState(message);
      case "control": {
        const wasDriving = delegate?.id === me;
        delegate = message.delegate ? {id: message.delegate, name: message.delegate_name} : null;
        if (drives()) scheduleSend();
        else if (wasDriving && following && latest) resync();  // control taken back: show the room's state
        return render();
      }
      case "members":
        members = message;
        return render();
      case "problem": return page.showNotice(`Room: ${message.problem.detail ?? message.problem.title}`);
      case "ended": return showEnded(message.reason);
      default: return undefined;
    }
  }

  function onState(message) {
    if (message.robot !== undefined) robotByRev.set(message.robot_rev, message.robot);
    latest = {...message, robot: robotByRev.get(message.robot_rev) ?? message.robot};
    if (message.driver === me) return;  // the echo of this tab's own state
    if (applies()) apply(latest);
  }

  /** Apply the room's latest q, step, camera and view again, whatever this tab shows now (and its robot if it differs). */
  function resync() {
    shared = {robot: shared.robot};
    apply(latest);
  }

  /** Show the room's state through this page's own session, as a link or the sliders would. */
  function apply(roomState) {
    const {robot, q, step, camera, view, evaluated} = roomState;
    if (robot !== undefined && robot !== null && canonicalJSON(robot) !== canonicalJSON(shared.robot ?? null)) {
      shared = {...shared, robot, q};
      pendingQ = q ?? null;
      pendingEvaluated = evaluated ?? null;
      page.load(typeof robot === "string" ? {base: robot, q: q ?? []} : {spec: robot, q: q ?? []});
    } else if (evaluated) {  // evaluated once for every follower: nothing to send to this page's session
      shared.q = q;
      if (!robotShown(robot) || !page.showFollowed({q, evaluated})) [pendingQ, pendingEvaluated] = [q ?? null, evaluated];
    } else if (q && canonicalJSON(q) !== canonicalJSON(shared.q ?? null)) {
      shared.q = q;
      if (!robotShown(robot)) pendingQ = q;
      else page.setJointValues({q});
    }
    if (view && canonicalJSON(view) !== canonicalJSON(shared.view ?? null)) {
      shared.view = view;
      page.setView(view);
    }
    if (camera && canonicalJSON(camera) !== canonicalJSON(shared.camera ?? null)) {
      shared.camera = camera;
      if (evaluated) return showStep(step);  // the room's shared scene has the camera
      cameraQuietUntil = performance.now() + CAMERA_QUIET_MS;
      page.send({type: "camera", ...cameraMessage(camera)});
    }
    showStep(step);
  }

  function showStep(step) {
    if (step === undefined || step === null) return;
    shared.step = step;
    pendingStep = showRoomStep(step) ? null : step;
  }

  /**
   * Highlight the room's step ("<kind>:<index>", ":closed" when the driver closed it) and open or close it as
   * the driver has it; false while that step has not arrived. On a phone the page does not scroll to it (it sits
   * right under the 3D view, which stays in sight).
   */
  function showRoomStep(step) {
    const [kind, index, closed] = String(step).split(":");
    const scrolled = window.scrollY;
    if (PHONE.matches && page.tabs.current() !== "derivation") page.tabs.show("derivation");
    if (!page.derivation.showStep(`${kind}:${index}`)) return false;
    const element = page.derivation.currentStep();
    if (element) element.open = closed !== "closed";
    if (PHONE.matches) window.scrollTo({top: scrolled, behavior: "instant"});
    return true;
  }

  /** The page has accepted the room's robot (not an earlier one, whose reply may come while the room's loads). */
  function robotShown(robot) {
    return page.robot() !== null && canonicalJSON(page.robotPayload()) === canonicalJSON(robot ?? shared.robot ?? null);
  }

  function cameraMessage({position, look_at: lookAt, up}) {
    return Object.fromEntries(Object.entries({position, look_at: lookAt, up}).filter(([, value]) => value));
  }

  page.on("accepted", () => {
    if (!room) return;
    if ((pendingQ || pendingEvaluated) && robotShown(shared.robot)) {
      if (pendingEvaluated) page.showFollowed({q: pendingQ, evaluated: pendingEvaluated});
      else page.setJointValues({q: pendingQ});
      pendingQ = pendingEvaluated = null;
    }
    if (drives()) scheduleSend();
  });
  page.on("numbers", () => {
    if (pendingStep !== null && applies() && showRoomStep(pendingStep)) pendingStep = null;
    if (drives()) scheduleSend();
  });
  // a follower who drags the 3D view's gizmo moves only their own page: the room's q comes back at once
  page.on("ik", () => {
    if (room && applies() && !drives() && latest?.q) resync();
  });
  page.on("message:camera", (camera) => {
    if (!drives() || performance.now() < cameraQuietUntil) return;
    const {position, look_at: lookAt, up} = camera;
    sendChanges({camera: {position, look_at: lookAt, up}});
  });

  // a step opened, a toggle clicked: neither passes through the session, so a driver's page looks for them
  document.addEventListener("click", () => { if (drives()) setTimeout(scheduleSend, 0); }, {capture: true});
  document.addEventListener("keyup", () => { if (drives()) scheduleSend(); }, {capture: true});
  setInterval(() => {
    if (pendingStep !== null && applies() && showRoomStep(pendingStep)) pendingStep = null;
  }, 500);

  // ---- a driver's changes ----

  function scheduleSend() {
    if (sendTimer !== null || socket?.readyState !== WebSocket.OPEN) return;
    sendTimer = setTimeout(() => {
      sendTimer = null;
      if (drives()) sendChanges(localState());
    }, SEND_INTERVAL_MS);
  }

  function localState() {
    const state = {view: {...page.state.view}};
    // robot and q only while the page has an accepted robot (q is then that robot's)
    if (page.robot() !== null) Object.assign(state, {robot: page.robotPayload(), q: [...page.state.q]});
    const step = page.derivation.stepKey();
    if (step !== null) state.step = page.derivation.currentStep()?.open === false ? `${step}:closed` : step;
    return state;
  }

  /** Send the fields that differ from what this tab last sent or applied. */
  function sendChanges(candidate) {
    if (socket?.readyState !== WebSocket.OPEN) return;
    const changes = {};
    for (const [key, value] of Object.entries(candidate)) {
      if (canonicalJSON(value) !== canonicalJSON(shared[key] ?? null)) changes[key] = value;
    }
    if (changes.robot !== undefined) changes.q = candidate.q;  // a new robot resets the room's q
    if (!Object.keys(changes).length) return;
    Object.assign(shared, changes);
    socket.send(JSON.stringify({type: "state", ...changes}));
  }

  // ---- student: following ----

  function setFollowing(on) {
    following = on;
    socket?.readyState === WebSocket.OPEN && socket.send(JSON.stringify({type: "follow", on}));
    if (!on && latest?.evaluated) {
      // the room's evaluation stops here: this page's own session takes over at the room's q and camera
      page.setJointValues({q: page.state.q});
      if (latest.camera) page.send({type: "camera", ...cameraMessage(latest.camera)});
    }
    if (on && latest) {
      shared = {};  // re-apply everything: this tab may have wandered anywhere
      apply(latest);
    }
    render();
  }

  // ---- instructor: control and the end ----

  function send(message) {
    if (socket?.readyState === WebSocket.OPEN) socket.send(JSON.stringify(message));
  }

  /** End room asks in the bar (a browser pop-up would cover the projected page). */
  function askToEnd(on) {
    confirmingEnd = on;
    render();
  }

  // ---- rendering ----

  function showEnded(reason, code = room?.code, detail = null) {
    ended = reason;
    endedAs = room?.role ?? "student";
    const text = detail ?? ENDED_TEXT[reason] ?? ENDED_TEXT.gone;
    if (room?.role === "instructor") sessionStorage.removeItem(STORAGE_KEY);
    room = null;
    socket?.close(1000);
    socket = null;
    delete document.body.dataset.room;
    controls.hidden = endedAs === "student";  // a student's page is no instructor's
    startButton.disabled = false;
    showCard(false);
    lockControls();
    renderEndedBar(bar, code, text);
  }

  function render(status = null) {
    lockControls();
    if (!room) {
      if (!ended) bar.hidden = true;
      return;
    }
    renderRoomBar(bar, {room, status, members, delegate, me, myName, following, confirmingEnd}, barActions);
  }

  const barActions = {send, askToEnd, setFollowing, rename, leave, toggleCard: () => showCard(!card.shown())};

  // the join card: what the projector shows so students can join
  const card = createJoinCard();
  function showCard(on) {
    if (on && room) card.show(room);
    else card.hide();
  }

  // a reload keeps an instructor's room (the token is in this tab's sessionStorage); a ?room= link joins one
  const stored = JSON.parse(sessionStorage.getItem(STORAGE_KEY) ?? "null");
  if (stored?.code && stored?.token) enter({code: stored.code, role: "instructor", token: stored.token, title: null, join_url: `/?room=${stored.code}`});
  else if (query.get("room")) joinAsStudent(query.get("room"));

  return {
    get code() { return room?.code ?? null; },
    get role() { return room?.role ?? null; },
    get following() { return following; },
    get member() { return me; },
  };
}
