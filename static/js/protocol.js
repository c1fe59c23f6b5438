// The page session's protocol (docs/page.md, "The session websocket"): which session is open, which robot it
// accepted, and which replies are current. One owner for the numbering that robot requests and state seqs share.

const SENT_STATES_KEPT = 64;
const STATE_INTERVAL_MS = 16;  // about one state message per display frame; the server coalesces too

/**
 * The protocol over a session: ``send(message)`` is session.js's, ``currentState()`` gives the {q, qd, qdd} a state
 * sends. It never touches the page: main.js asks it what a message means and what to send, and shows the result.
 */
export function createProtocol(send, currentState) {
  let sid = null;              // the session that said hello on the open socket (null while disconnected)
  let counter = 0;             // numbers robot requests and state seqs alike: a problem's "request" echoes either
  let sentRobot = null;        // {request, payload, draft} of the latest robot message
  const unansweredRobots = new Set();  // request numbers of robot messages awaiting a reply
  let accepted = null;         // {robot, payload, draft}: the server's description of the robot it accepted last,
  //                              what the page sent for it (the draft may be ahead) and the draft it came from
  let firstCurrentSeq = 0;     // replies to states numbered below this are stale
  const sentStates = new Map();  // seq → the q sent with it (the latest few), for the numbers that answer it
  let stateTimer = null;
  let lastStateSent = -Infinity;

  function stale() {
    firstCurrentSeq = counter + 1;
  }

  function sendState() {
    if (!accepted) return false;
    const {q, qd, qdd} = currentState();
    lastStateSent = performance.now();
    counter += 1;
    sentStates.set(counter, q.slice());
    if (sentStates.size > SENT_STATES_KEPT) sentStates.delete(sentStates.keys().next().value);
    send({type: "state", seq: counter, q, qd, qdd});
    return true;
  }

  return {
    /** The id of the open session, null while disconnected. */
    sid: () => sid,
    /** The robot the server accepted last (its description), null while none is. */
    robot: () => accepted?.robot ?? null,
    /** What the page sent for the accepted robot (a built-in id or a spec), null while none is accepted. */
    robotPayload: () => accepted?.payload ?? null,

    /** A hello: a new session, which has no robot until it accepts one again. */
    hello(message) {
      sid = message.sid;
      accepted = null;
      unansweredRobots.clear();
    },
    /** The socket closed: no session until the next hello. */
    disconnected() {
      sid = null;
    },
    /** The robot is being replaced: no states, and nothing for the views, until the server accepts the new one. */
    forgetRobot() {
      accepted = null;
    },

    /** Send a robot ({payload, draft}); false while no session is open (it is sent again after the next hello). */
    sendRobot(payload, draft) {
      if (sid === null) return false;
      counter += 1;
      sentRobot = {request: counter, payload: structuredClone(payload), draft: structuredClone(draft)};
      unansweredRobots.add(counter);
      send({type: "robot", request: counter, robot: sentRobot.payload});
      return true;
    },
    /**
     * A robot reply: {robot, payload, draft} when it answers the latest robot sent (replies to states sent before
     * it are stale from now on), null when it answers an edit since superseded.
     */
    robotAccepted(message) {
      unansweredRobots.delete(message.request);
      if (message.request !== sentRobot?.request) return null;
      accepted = {robot: message.robot, payload: sentRobot.payload, draft: sentRobot.draft};
      stale();
      return accepted;
    },
    /**
     * What a problem message is about: "robot" (the latest robot sent was refused), "superseded" (an earlier
     * robot, or a state of an earlier robot: it no longer matters) or "current" (a bad state or view message).
     */
    problemAbout(request) {
      if (unansweredRobots.delete(request)) return request === sentRobot.request ? "robot" : "superseded";
      return request === null || request === undefined || request >= firstCurrentSeq ? "current" : "superseded";
    },
    /** Does a numbers message answer a state of the current robot? (A refresh carries the seq it re-evaluated.) */
    isCurrent: (seq) => seq >= firstCurrentSeq,
    /** The q sent with state ``seq``, if it is one of the latest few. */
    sentQ: (seq) => sentStates.get(seq),
    /** The joints were set from elsewhere (a 3D drag, a followed room): replies to states sent before are stale. */
    stale,

    /** Send the current state at once (nothing before a robot is accepted). */
    sendState,
    /**
     * The first move is sent at once, later ones at most every STATE_INTERVAL_MS with the last value.
     * A timer, not requestAnimationFrame: frames slow down while the 3D view renders in software.
     */
    scheduleState() {
      if (stateTimer !== null) return;
      const wait = lastStateSent + STATE_INTERVAL_MS - performance.now();
      if (wait <= 0) sendState();
      else stateTimer = setTimeout(() => { stateTimer = null; sendState(); }, wait);
    },
  };
}
