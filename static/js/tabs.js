// The right column's tabs (derivation, conventions, drive-train lab): one panel shown at a time, the choice in
// body[data-tab] so the layout can widen the column for the lab; onShow(name) lets a view load on first open.

export function createTabs(tablist, {onShow = () => {}} = {}) {
  const tabs = [...tablist.querySelectorAll("[role=tab]")];

  function show(name) {
    for (const tab of tabs) {
      const selected = tab.dataset.tab === name;
      tab.setAttribute("aria-selected", String(selected));
      tab.tabIndex = selected ? 0 : -1;
      document.getElementById(tab.getAttribute("aria-controls")).hidden = !selected;
    }
    document.body.dataset.tab = name;
    onShow(name);
  }

  for (const tab of tabs) tab.addEventListener("click", () => show(tab.dataset.tab));
  tablist.addEventListener("keydown", (event) => {
    const index = tabs.indexOf(document.activeElement);
    if (index < 0 || (event.key !== "ArrowRight" && event.key !== "ArrowLeft")) return;
    const next = tabs[(index + (event.key === "ArrowRight" ? 1 : tabs.length - 1)) % tabs.length];
    next.focus();
    show(next.dataset.tab);
  });
  document.body.dataset.tab = "derivation";
  return {show, current: () => document.body.dataset.tab};
}
