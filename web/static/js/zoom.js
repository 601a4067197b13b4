// Zooming into a decimated chart: the server sent its line traces cut to the chart's width
// (the smallest and the largest point of each pixel column); when the x axis is zoomed or
// panned (plotly's plotly_relayout), the visible range is fetched again (x0, x1: every point
// of it, once the range is narrow enough) and drawn in place, the axes as the person left
// them; autoscale (a double click) draws the whole chart again.

import { PLOT_CONFIG, decodeTrace } from "./charts.js";

const SETTLE_MS = 120; // a drag or a wheel zoom fires several relayouts: fetch once it rests

/** The x range a plotly_relayout event sets, or null (a y-only zoom, a resize...). */
function xRange(ev) {
  const r = ev["xaxis.range"];
  const x0 = ev["xaxis.range[0]"] ?? (Array.isArray(r) ? r[0] : undefined);
  const x1 = ev["xaxis.range[1]"] ?? (Array.isArray(r) ? r[1] : undefined);
  if (typeof x0 !== "number" || typeof x1 !== "number" || !(x0 < x1)) return null;
  return [x0, x1];
}

/** Follow the zoom of `chart`: `fetchRange(x0, x1)` resolves with the chart's figure entry
 * for that range, `whole()` gives the entry drawn unzoomed, `drawn(entry)` is told what the
 * chart shows. Attached once a chart; later calls only update the callbacks. */
export function followZoom(chart, { fetchRange, whole, drawn }) {
  if (chart._zoom) {
    Object.assign(chart._zoom, { fetchRange, whole, drawn });
    return;
  }
  const z = { fetchRange, whole, drawn, timer: null, seq: 0, zoomed: false };
  chart._zoom = z;
  const show = async (entry, seq) => {
    if (seq !== z.seq || !entry) return;
    // the layout as it is (the zoomed ranges): only the data change
    const data = (entry.figure.data || []).map(decodeTrace);
    await (chart._plotly || window.Plotly).react(chart, data, chart.layout, PLOT_CONFIG);
    z.drawn(entry);
    chart.dispatchEvent(new CustomEvent("rl:zoomed", { bubbles: true, detail: entry.x_range || null }));
  };
  chart.on("plotly_relayout", (ev) => {
    if (!ev) return;
    if (ev["xaxis.autorange"] === true) {
      clearTimeout(z.timer);
      const seq = ++z.seq;
      if (!z.zoomed) return;
      z.zoomed = false;
      show(z.whole(), seq);
      return;
    }
    const range = xRange(ev);
    if (!range) return;
    clearTimeout(z.timer);
    const seq = ++z.seq;
    z.timer = setTimeout(async () => {
      try {
        const entry = await z.fetchRange(range[0], range[1]);
        z.zoomed = true;
        await show(entry, seq);
      } catch (e) {
        z.drawn(null, e);
      }
    }, SETTLE_MS);
  });
}

/** Forget a chart's zoom following (the chart was purged: its plotly handlers are gone). */
export function unfollowZoom(chart) {
  if (chart._zoom) clearTimeout(chart._zoom.timer);
  chart._zoom = null;
}
