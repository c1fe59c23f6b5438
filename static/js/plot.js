// Line plots on uPlot (vendored in static/vendor/uplot/): sized to their container (and resized with it), with a
// vertical marker (the playback time of a simulation, the current joint value of a sweep).

import uPlot from "../vendor/uplot/uPlot.esm.js";
import {h} from "./dom.js";

const HEIGHT = 170;
let stylesheet = null;

/** uPlot's own stylesheet, added once to the page's head (no edit of index.html needed). */
function loadStylesheet() {
  stylesheet ??= document.head.appendChild(h("link", {rel: "stylesheet", href: "/static/vendor/uplot/uPlot.min.css"}));
}

export const JOINT_COLORS = ["#1d5fc4", "#d9480f", "#2f9e44", "#ae3ec9", "#e8a10a", "#0c8599", "#e64980", "#5c940d"];

/**
 * A plot in `container`: `series` [{label, stroke, width?, dash?, scale?}], x axis labelled `xLabel`, y axes
 * `axes` [{label, scale?, side?}] (one y axis on the left by default). setData([xs, ys…]); setMarker(x or null).
 */
export function createPlot(container, {title, xLabel, series, axes = [{label: ""}], height = HEIGHT}) {
  loadStylesheet();
  let marker = null;
  let plot = null;
  let data = [[], ...series.map(() => [])];
  const markerLine = h("div", {class: "plot-marker", hidden: true});
  const scales = {x: {time: false}};
  // a constant series (τ = 0 in free fall) gets a range around it rather than uPlot's default 0…100
  const range = (u, min, max) => (min === max ? [min - 1, max + 1] : uPlot.rangeNum(min, max, 0.1, true));
  for (const axis of axes) scales[axis.scale ?? "y"] = {auto: true, range};

  function options(width) {
    return {
      title,
      width,
      height,
      scales,
      legend: {live: true},
      cursor: {drag: {x: false, y: false}, points: {size: 6}},
      series: [{label: xLabel, value: (u, v) => (v === null || v === undefined ? "—" : v.toFixed(3))},
        ...series.map((s) => ({
          label: s.label, stroke: s.stroke, width: s.width ?? 1.5, dash: s.dash, scale: s.scale ?? "y", points: {show: false},
          value: (u, v) => (v === null || v === undefined ? "—" : formatValue(v)),
        }))],
      axes: [{label: xLabel, size: 36, labelSize: 16, font: "11px system-ui, sans-serif", labelFont: "12px system-ui, sans-serif"},
        ...axes.map((a) => ({
          label: a.label, scale: a.scale ?? "y", side: a.side ?? 3, size: 54, labelSize: 16, grid: {show: (a.side ?? 3) === 3},
          font: "11px system-ui, sans-serif", labelFont: "12px system-ui, sans-serif", values: (u, ticks) => ticks.map(formatTick),
        }))],
      hooks: {setSize: [() => placeMarker()], ready: [() => placeMarker()]},
    };
  }

  function build() {
    const width = Math.max(200, Math.floor(container.clientWidth));
    plot?.destroy();
    plot = new uPlot(options(width), data, container);
    plot.over.append(markerLine);
    placeMarker();
  }

  function placeMarker() {
    if (!plot || marker === null || !Number.isFinite(marker) || data[0].length === 0) {
      markerLine.hidden = true;
      return;
    }
    const left = plot.valToPos(marker, "x");
    markerLine.hidden = !(left >= 0 && left <= plot.over.clientWidth + 0.5);
    markerLine.style.left = `${left}px`;
  }

  let lastWidth = 0;
  const observer = new ResizeObserver(() => {
    const width = Math.floor(container.clientWidth);
    if (!plot || width < 50 || Math.abs(width - lastWidth) < 1) return;
    lastWidth = width;
    plot.setSize({width, height});
  });
  observer.observe(container);
  build();
  lastWidth = Math.floor(container.clientWidth);

  return {
    setData(next) {
      data = next;
      plot.setData(data);
      placeMarker();
    },
    setMarker(value) {
      marker = value;
      placeMarker();
    },
    get data() { return data; },
    get width() { return plot.width; },
    get uplot() { return plot; },
    destroy() {
      observer.disconnect();
      plot?.destroy();
      plot = null;
    },
  };
}

function formatValue(v) {
  const magnitude = Math.abs(v);
  if (magnitude !== 0 && (magnitude < 1e-3 || magnitude >= 1e5)) return v.toExponential(2);
  return v.toPrecision(4);
}

function formatTick(v) {
  if (v === null || v === undefined) return "";
  const magnitude = Math.abs(v);
  if (magnitude !== 0 && (magnitude < 1e-3 || magnitude >= 1e5)) return v.toExponential(1);
  return String(Number(v.toPrecision(6)));
}
