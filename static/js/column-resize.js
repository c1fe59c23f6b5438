// The derivation column's width (issue 20): a drag handle between the 3D view and the right column, its width kept in
// localStorage. Wide screens only (three columns, at least 1366 px; not in projector mode or the lab's own layout);
// the 3D view keeps at least CENTRE_MIN px. Arrow keys move the handle too,
// a double click goes back to the default width.

const KEY = "dhlab.derivationWidth";
const MIN = 320;
const CENTRE_MIN = 580;  // the 3D view (its frame has a border) stays over viser's 576 px phone layout
const STEP = 24;

export function createColumnResizer(layout, left, right) {
  const handle = document.createElement("div");
  handle.className = "column-resizer";
  handle.setAttribute("role", "separator");
  handle.setAttribute("aria-orientation", "vertical");
  handle.setAttribute("aria-label", "Width of the derivation column (drag, or arrow keys; double click resets)");
  handle.tabIndex = 0;
  layout.append(handle);

  /** The widest the column may be now: the 3D view keeps CENTRE_MIN px. */
  function widest() {
    const style = getComputedStyle(layout);
    const gaps = 2 * parseFloat(style.columnGap || "0") + parseFloat(style.paddingLeft) + parseFloat(style.paddingRight);
    return Math.max(MIN, layout.clientWidth - left.getBoundingClientRect().width - gaps - CENTRE_MIN);
  }

  function apply(width, save) {
    const clamped = Math.round(Math.min(widest(), Math.max(MIN, width)));
    layout.style.setProperty("--right-width", `${clamped}px`);
    handle.setAttribute("aria-valuenow", String(clamped));
    if (save) {
      try { localStorage.setItem(KEY, String(clamped)); } catch { /* private mode: the width lasts this visit */ }
    }
    return clamped;
  }

  function saved() {
    try {
      const value = Number(localStorage.getItem(KEY));
      return Number.isFinite(value) && value > 0 ? value : null;
    } catch {
      return null;
    }
  }

  function reset() {
    layout.style.removeProperty("--right-width");
    try { localStorage.removeItem(KEY); } catch { /* nothing kept */ }
  }

  handle.addEventListener("pointerdown", (event) => {
    event.preventDefault();
    handle.setPointerCapture(event.pointerId);
    handle.classList.add("dragging");
    const move = (e) => {
      const style = getComputedStyle(layout);
      const edge = layout.getBoundingClientRect().right - parseFloat(style.paddingRight);
      apply(edge - e.clientX - parseFloat(style.columnGap || "0") / 2, false);
    };
    const up = () => {
      handle.classList.remove("dragging");
      handle.removeEventListener("pointermove", move);
      handle.removeEventListener("pointerup", up);
      handle.removeEventListener("pointercancel", up);
      apply(right.getBoundingClientRect().width, true);
    };
    handle.addEventListener("pointermove", move);
    handle.addEventListener("pointerup", up);
    handle.addEventListener("pointercancel", up);
  });
  handle.addEventListener("keydown", (event) => {
    const delta = {ArrowLeft: STEP, ArrowRight: -STEP}[event.key];
    if (!delta) return;
    event.preventDefault();
    apply(right.getBoundingClientRect().width + delta, true);
  });
  handle.addEventListener("dblclick", reset);
  window.addEventListener("resize", () => {
    const width = saved();
    if (width) apply(width, false);  // a narrower window narrows the column, the kept width comes back when it grows
  });

  const width = saved();
  if (width) apply(width, false);
  return {
    /** Set the width in pixels (kept), as a drag would: for tests and the keyboard. */
    setWidth: (value) => apply(value, true),
    reset,
  };
}
