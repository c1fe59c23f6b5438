// What a classroom room shows (docs/rooms.md): the bar at the foot of the page — before a room starts (its title),
// for the instructor (students, control, the join code, End room), for a student (following, stepping out, their
// name), after the end — and the join card the projector shows. Rendering only: room.js keeps the room's state
// and passes in what to draw and what the buttons do.

import {h} from "./dom.js";

const UI_KEY = "dhlab.room.ui.v1";    // sessionStorage: whether this tab's students list is open (kept over a reload)
const TITLE_MAX = 100;                // the REST API's limit on a room's title

/** The bar before a room starts: its title (optional), Start, Cancel. ``start(title)``, ``cancel()``. */
export function renderStartForm(bar, {start, cancel}) {
  const title = h("input", {type: "text", id: "room-title", maxlength: TITLE_MAX, placeholder: "e.g. Lecture 5: the Jacobian", "aria-label": "Room title (optional)"});
  const form = h("form", {class: "room-start-form", onsubmit: (event) => {
    event.preventDefault();
    start(title.value.trim());
  }},
  h("label", {class: "room-title-field"}, h("span", {}, "Start a room · title "), title),
  h("button", {type: "submit", class: "button", id: "room-start-confirm"}, "Start"),
  h("button", {type: "button", class: "button", onclick: cancel}, "Cancel"));
  bar.dataset.mode = "starting";
  bar.hidden = false;
  bar.replaceChildren(form);
  title.focus();
}

/**
 * Draw the bar of a room that is on. ``view``: {room, status, members, delegate, me, myName, following,
 * confirmingEnd}; ``actions``: {send(message), askToEnd(on), setFollowing(on), rename(name), leave(), toggleCard()}.
 */
export function renderRoomBar(bar, view, actions) {
  const {room, status} = view;
  bar.hidden = false;
  const parts = [h("span", {class: "room-label"}, "Room "), h("strong", {class: "room-code"}, room.code)];
  if (room.title) parts.push(h("span", {class: "room-title"}, ` · ${room.title}`));
  if (status) parts.push(h("span", {class: "room-status"}, ` · ${status}`));
  if (room.role === "instructor") instructorParts(bar, parts, view, actions);
  else studentParts(bar, parts, view, actions);
  bar.replaceChildren(...parts);
}

function instructorParts(bar, parts, {members, delegate, confirmingEnd}, {send, askToEnd, toggleCard}) {
  bar.dataset.mode = "instructor";
  const students = members?.students ?? 0;
  const followingCount = members?.following ?? 0;
  parts.push(h("span", {class: "room-members-count"}, ` · ${students} student${students === 1 ? "" : "s"}, ${followingCount} following`));
  if (delegate) {
    parts.push(h("span", {class: "room-delegate"}, ` · ${delegate.name} has control`),
      h("button", {type: "button", class: "button button-small", id: "room-take-back", onclick: () => send({type: "take_back"})}, "Take back control"));
  } else {
    parts.push(h("span", {class: "room-delegate"}, " · you drive"));
  }
  const list = h("ul", {class: "room-member-list"}, ...(members?.members ?? []).filter((m) => m.role === "student").map((member) => h("li", {dataset: {member: member.id}},
    h("span", {class: "room-member-name"}, member.name),
    h("span", {class: `room-member-follow ${member.follow ? "on" : "off"}`}, member.follow ? "following" : "exploring"),
    member.id === delegate?.id
      ? h("span", {class: "room-member-control"}, "has control")
      : h("button", {type: "button", class: "link-button room-hand", onclick: () => send({type: "hand", to: member.id})}, "hand control"))));
  const studentsList = h("details", {class: "room-members", open: membersOpen()}, h("summary", {}, "Students"),
    list.children.length ? list : h("p", {class: "placeholder"}, "Nobody has joined yet."));
  studentsList.addEventListener("toggle", () => sessionStorage.setItem(UI_KEY, JSON.stringify({members: studentsList.open})));
  parts.push(studentsList,
    h("button", {type: "button", class: "button button-small", id: "room-show-code", onclick: toggleCard}, "Show join code"));
  if (confirmingEnd) {
    parts.push(h("span", {class: "room-end room-end-confirm", role: "alert"}, "End the room for every student? ",
      h("button", {type: "button", class: "button button-small button-danger", id: "room-end-confirm", onclick: () => send({type: "end"})}, "End it"),
      h("button", {type: "button", class: "button button-small", id: "room-end-cancel", onclick: () => askToEnd(false)}, "Cancel")));
  } else {
    parts.push(h("button", {type: "button", class: "button button-small room-end", id: "room-end", onclick: () => askToEnd(true)}, "End room"));
  }
}

function membersOpen() {
  // the list shown now: a click flips its open at once, its toggle event (which saves it) comes a task later,
  // and a members update that re-renders in between must not close what the instructor just opened
  const shown = document.querySelector("details.room-members");
  return shown ? shown.open : JSON.parse(sessionStorage.getItem(UI_KEY) ?? "{}").members === true;
}

function studentParts(bar, parts, {delegate, me, myName, following}, {setFollowing, rename, leave}) {
  const inControl = delegate?.id === me;
  bar.dataset.mode = following ? (inControl ? "driving" : "following") : "exploring";
  const text = following
    ? (inControl ? "You have control: the room follows your moves." : `Following the instructor${delegate ? ` (${delegate.name} has control)` : ""}.`)
    : "Exploring on your own: the room goes on without you.";
  parts.push(h("span", {class: "room-follow-text"}, ` · ${text}`),
    following
      ? h("button", {type: "button", class: "button button-small", id: "room-step-out", onclick: () => setFollowing(false)}, "Step out")
      : h("button", {type: "button", class: "button button-small", id: "room-step-in", onclick: () => setFollowing(true)}, "Step back in"),
    h("label", {class: "room-name"}, "Your name ",
      h("input", {type: "text", id: "room-name", maxlength: 40, value: myName ?? "", placeholder: "Student", onchange: (event) => rename(event.target.value)})),
    h("button", {type: "button", class: "link-button room-leave", onclick: leave}, "Leave room"));
}

/** Draw the bar of a room that has ended: why, and that the page goes on on its own. */
export function renderEndedBar(bar, code, text) {
  bar.hidden = false;
  bar.dataset.mode = "ended";
  bar.replaceChildren(h("span", {class: "room-ended"}, code ? `Room ${code}: ${text}` : text),
    h("span", {class: "room-hint"}, " You can go on exploring on your own."),
    h("button", {type: "button", class: "button button-small", onclick: () => { bar.hidden = true; }}, "Dismiss"));
}

/** The join card, what the projector shows so students can join: {show(room), hide(), shown()}. */
export function createJoinCard() {
  const card = h("div", {class: "room-card", id: "room-card", role: "dialog", "aria-label": "Join this room"});
  return {
    show(room) {
      const url = new URL(room.join_url, location.origin).href;
      card.replaceChildren(
        h("p", {class: "room-card-lead"}, "Join the room at"),
        h("p", {class: "room-card-url"}, h("a", {href: url, target: "_blank", rel: "noopener"}, url)),
        h("p", {class: "room-card-code", id: "room-card-code"}, room.code),
        h("img", {class: "room-card-qr", alt: `QR code for ${url}`, src: `/api/rooms/${encodeURIComponent(room.code)}/qr.svg?base=${encodeURIComponent(location.origin)}`}),
        h("button", {type: "button", class: "button", onclick: () => card.remove()}, "Close"));
      document.body.append(card);
    },
    hide: () => card.remove(),
    shown: () => card.isConnected,
  };
}
