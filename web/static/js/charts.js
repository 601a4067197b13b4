// A chart in its card: plotly's options and the chart's layout (the card's heading carries
// the title, the width follows the card, a legend below the chart gets the room its rows need).

// plotly.js in two bundles of the same version: the cartesian one (2D traces: scatter, bar,
// box, histogram, heatmap, contour...; 1.5 MB) draws every 2D chart, the full one (4.8 MB,
// from the plotly wheel) only the WebGL charts (the 3D surfaces), loaded when one is drawn.
const PLOTLY_2D = "/static/vendor/plotly-cartesian.min.js";
const PLOTLY_FULL = "/static/vendor/plotly.min.js";
let plotly2d = null;
let plotlyFull = null;

function loadScript(src) {
  return new Promise((resolve, reject) => {
    const script = document.createElement("script");
    script.src = src;
    script.onload = resolve;
    script.onerror = () => reject(new Error(`${src} could not be loaded`));
    document.head.append(script);
  });
}

/** plotly.js's cartesian bundle (the global `Plotly`), loaded once: a page loads it when
 * it has asked for its first figures, so that it compiles while the server builds them,
 * and never stands between the page's first requests. */
export function whenPlotly() {
  if (!plotly2d) {
    plotly2d = window.Plotly
      ? Promise.resolve(window.Plotly)
      : loadScript(PLOTLY_2D).then(() => {
          if (!window.Plotly) throw new Error("plotly.js did not load");
          return window.Plotly;
        });
  }
  return plotly2d;
}

/** The full plotly.js (gl3d and the other WebGL traces), loaded once, when a chart needs
 * it; it is kept apart from the global `Plotly` (the cartesian bundle, which drew the
 * page's other charts): each chart is drawn, redrawn and purged by the bundle that drew it. */
export function whenPlotlyFull() {
  if (!plotlyFull) {
    plotlyFull = whenPlotly().then((Plotly2d) => {
      let full = null;
      // the bundle ends with `window.Plotly = Plotly`: caught here, as it runs
      Object.defineProperty(window, "Plotly", {
        configurable: true,
        get: () => Plotly2d,
        set: (v) => { full = v; },
      });
      const restore = () =>
        Object.defineProperty(window, "Plotly", { configurable: true, writable: true, value: Plotly2d });
      return loadScript(PLOTLY_FULL).then(
        () => {
          restore();
          if (!full) throw new Error("plotly.js (full) did not load");
          return full;
        },
        (e) => {
          restore();
          throw e;
        },
      );
    });
  }
  return plotlyFull;
}

/** The typed array of each dtype of plotly's typed-array specs ({dtype, bdata}: base64
 * of little-endian values, as the server sends arrays). */
export const DTYPES = {
  f8: Float64Array, f4: Float32Array, i4: Int32Array, i2: Int16Array, i1: Int8Array,
  u4: Uint32Array, u2: Uint16Array, u1: Uint8Array, u1c: Uint8ClampedArray,
};
const NATIVE = typeof Uint8Array.fromBase64 === "function";

/** The bytes of base64 text: the browser's own decoder where it has one (throws on text
 * that is not base64). */
export function base64Bytes(text) {
  if (NATIVE) return Uint8Array.fromBase64(text);
  const bin = atob(text);
  const bytes = new Uint8Array(bin.length);
  for (let k = 0; k < bin.length; k += 1) bytes[k] = bin.charCodeAt(k);
  return bytes;
}

/** A spec's values as its typed array, decoded by the browser (null when it cannot be:
 * left to plotly.js, which says what is wrong with it). */
function typed(v) {
  const Typed = DTYPES[v.dtype];
  if (!Typed || (v.shape !== undefined && String(v.shape).includes(","))) return null;
  let bytes;
  try {
    bytes = base64Bytes(v.bdata);
  } catch {
    return null;
  }
  if (bytes.byteLength % Typed.BYTES_PER_ELEMENT) return null;
  return new Typed(bytes.buffer, 0, bytes.byteLength / Typed.BYTES_PER_ELEMENT);
}

/** A trace's one-dimensional typed-array specs (x, y, ...) decoded by the browser's own
 * base64 decoder (`Uint8Array.fromBase64`) into the typed arrays plotly would make of them:
 * plotly.js decodes them in JavaScript, a sixth of the time it takes to draw a trace of
 * 22,000 points in a fresh page. The trace is copied, not changed; specs of more than one
 * dimension, nested ones, malformed ones and every spec in a browser without the decoder
 * are left to plotly.js. */
export function decodeTrace(trace) {
  if (!NATIVE || !trace || typeof trace !== "object") return trace;
  let out = trace;
  for (const [k, v] of Object.entries(trace)) {
    if (!v || typeof v !== "object" || typeof v.bdata !== "string") continue;
    const values = typed(v);
    if (!values) continue;
    if (out === trace) out = { ...trace };
    out[k] = values;
  }
  return out;
}

export const PLOT_CONFIG = {
  responsive: true,
  displaylogo: false,
  modeBarButtonsToRemove: ["lasso2d", "select2d"],
};

/** A figure's layout for its card: the card's heading carries the title, the width follows
 * the card. `fits`: the legend margins measured on the chart before (fitLegend), by legend. */
export function chartLayout(f, width = 0, fits = null) {
  const layout = { ...(f.figure.layout || {}), title: undefined, autosize: true };
  delete layout.width;
  if (!layout.height) layout.height = 380;
  const margin = { ...(layout.margin || {}) };
  margin.t = Math.min(margin.t === undefined ? 40 : margin.t, 36);
  if (window.innerWidth < 560) Object.assign(margin, { l: Math.min(margin.l ?? 60, 56), r: 12 });
  layout.margin = margin;
  // tick labels sit in the margins, never past the chart's edge: plotly need not measure
  // each against it at every draw (its "hide past div", a good part of a redraw's time)
  for (const k of Object.keys(layout)) {
    if (/^[xy]axis\d*$/.test(k) && layout[k] && layout[k].ticklabeloverflow === undefined) {
      layout[k] = { ...layout[k], ticklabeloverflow: "allow" };
    }
  }
  legendBelow(layout, f.figure.data || [], width || 520, fits);
  return layout;
}

const legendSigs = new WeakMap(); // layout -> its legend entries, for fitLegend
const measured = new WeakSet(); // layouts whose legend margin was measured before

/** After drawing: when the legend below the chart came out taller than the margin made
 * for it (plotly wraps and groups the entries its own way), grow the margin and the chart
 * by the difference, so the legend stays under the x axis's title. The measured margin is
 * kept on the chart for each legend it has shown (`chart._legendFits`) and used by a later
 * draw with the same entries, which then needs no second pass. */
export function fitLegend(chart, data, layout, P = window.Plotly) {
  if (!layout.legend || layout.legend.yref !== "container") return null;
  if (measured.has(layout)) return null; // its margin is the one measured for this legend
  const lg = chart.querySelector(".legend");
  if (!lg || !lg.getBBox) return null;
  const need = Math.ceil(lg.getBBox().height) + 64;
  if (!chart._legendFits) chart._legendFits = new Map();
  chart._legendFits.set(legendSigs.get(layout), need);
  const extra = need - layout.margin.b;
  if (extra <= 4 && extra >= -30) return null; // fits (a little room to spare is fine)
  layout.margin = { ...layout.margin, b: need };
  layout.height += extra;
  chart.style.height = `${layout.height}px`;
  // react, not relayout: a relayout of the height would end the chart's autosize (its
  // width following the card)
  return P.react(chart, data, layout, PLOT_CONFIG);
}

/** A horizontal legend below the chart sits at the bottom of the figure, under the x
 * axis's title, with the bottom margin grown to hold its rows (the margin measured for the
 * same entries, else an estimate from the entries and the chart's width). */
function legendBelow(layout, data, width, fits) {
  const lg = layout.legend || {};
  if (lg.orientation !== "h" || !(lg.y < 0) || layout.showlegend === false) return;
  const shown = data.filter((t) => t.showlegend !== false && t.name);
  if (shown.length < 2 && layout.showlegend !== true) return; // plotly shows no legend
  const names = shown.map((t) => String(t.name));
  const sig = names.join("\u0001");
  const m = layout.margin;
  const base = m.b ?? 60;
  let b;
  if (fits && fits.has(sig)) {
    b = fits.get(sig);
    measured.add(layout);
  } else {
    b = 64 + legendRows(shown, width - (m.l ?? 80) - (m.r ?? 80));
  }
  legendSigs.set(layout, sig);
  m.b = Math.max(base, b);
  layout.legend = { ...lg, yref: "container", y: 0, yanchor: "bottom", x: 0, xanchor: "left" };
  layout.height += Math.max(0, m.b - Math.max(base, 84));
}

let measure = null;

/** The width of a legend entry's text in plotly's 12 px legend font, as this browser sets
 * it. */
function textWidth(text) {
  if (!measure) {
    measure = document.createElement("canvas").getContext("2d");
    measure.font = '12px "Open Sans", verdana, arial, sans-serif';
  }
  return measure.measureText(text).width;
}

const ENTRY_H = 19; // plotly's legend entry of one line of 12 px text
const entryW = (t) => 40 + textWidth(String(t.name)) + 5; // symbol and gap, text, item gap

/** The height (pixels) of a horizontal legend of `shown` traces in a plot area `width`
 * wide, laid out as plotly does: without legend groups, every entry as wide as the widest
 * (unless all fit on one row), rows wrapping; with groups, each group a column of its
 * entries, columns wrapping. */
function legendRows(shown, width) {
  const maxWidth = Math.max(width, 100);
  if (!shown.some((t) => t.legendgroup)) {
    const widths = shown.map(entryW);
    if (widths.reduce((a, w) => a + w, 0) < maxWidth) return ENTRY_H + 8;
    const perRow = Math.max(1, Math.floor((maxWidth - 1) / Math.max(...widths)));
    return ENTRY_H * Math.ceil(shown.length / perRow) + 8;
  }
  const cols = new Map();
  shown.forEach((t, k) => {
    const g = t.legendgroup || `#${k}`;
    cols.set(g, [...(cols.get(g) || []), t]);
  });
  let height = 0;
  let rowTall = 0;
  let used = 0;
  for (const col of cols.values()) {
    const w = Math.max(...col.map(entryW));
    if (used && used + w > maxWidth) {
      height += ENTRY_H * rowTall + 10; // plotly's gap between rows of groups
      rowTall = 0;
      used = 0;
    }
    used += w;
    rowTall = Math.max(rowTall, col.length);
  }
  return height + ENTRY_H * rowTall + 8;
}
