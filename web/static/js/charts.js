// A chart in its card: plotly's options and the chart's layout (the card's heading carries
// the title, the width follows the card, a legend below the chart gets the room its rows need).

export const PLOT_CONFIG = {
  responsive: true,
  displaylogo: false,
  modeBarButtonsToRemove: ["lasso2d", "select2d"],
};

/** A figure's layout for its card: the card's heading carries the title, the width follows
 * the card. */
export function chartLayout(f, width = 0, fit = null) {
  const layout = { ...(f.figure.layout || {}), title: undefined, autosize: true };
  delete layout.width;
  if (!layout.height) layout.height = 380;
  const margin = { ...(layout.margin || {}) };
  margin.t = Math.min(margin.t === undefined ? 40 : margin.t, 36);
  if (window.innerWidth < 560) Object.assign(margin, { l: Math.min(margin.l ?? 60, 56), r: 12 });
  layout.margin = margin;
  legendBelow(layout, f.figure.data || [], width || 520, fit);
  return layout;
}

const legendSigs = new WeakMap(); // layout -> its legend entries, for fitLegend

/** After drawing: when the legend below the chart came out taller than the margin made
 * for it (plotly wraps and groups the entries its own way), grow the margin and the chart
 * by the difference, so the legend stays under the x axis's title. The measured margin is
 * kept on the chart and used by the next draw with the same legend entries, which then
 * needs no second pass. */
export function fitLegend(chart, data, layout) {
  if (!layout.legend || layout.legend.yref !== "container") return null;
  const lg = chart.querySelector(".legend");
  if (!lg || !lg.getBBox) return null;
  const need = Math.ceil(lg.getBBox().height) + 64;
  chart._legendFit = { sig: legendSigs.get(layout), b: need };
  const extra = need - layout.margin.b;
  if (extra <= 4 && extra >= -30) return null; // fits (a little room to spare is fine)
  layout.margin = { ...layout.margin, b: need };
  layout.height += extra;
  chart.style.height = `${layout.height}px`;
  // react, not relayout: a relayout of the height would end the chart's autosize (its
  // width following the card)
  return Plotly.react(chart, data, layout, PLOT_CONFIG);
}

/** A horizontal legend below the chart sits at the bottom of the figure, under the x
 * axis's title, with the bottom margin grown to hold its rows (the last measured margin
 * for the same entries, else an estimate from the entries and the chart's width). */
function legendBelow(layout, data, width, fit) {
  const lg = layout.legend || {};
  if (lg.orientation !== "h" || !(lg.y < 0) || layout.showlegend === false) return;
  const shown = data.filter((t) => t.showlegend !== false && t.name);
  if (shown.length < 2 && layout.showlegend !== true) return; // plotly shows no legend
  const names = shown.map((t) => String(t.name));
  const sig = names.join("\u0001");
  const m = layout.margin;
  const base = m.b ?? 60;
  let b;
  if (fit && fit.sig === sig) {
    b = fit.b;
  } else {
    // entries of one legend group stack in a column; groups and ungrouped entries wrap
    const cols = new Map();
    shown.forEach((t, k) => {
      const g = t.legendgroup || `#${k}`;
      cols.set(g, [...(cols.get(g) || []), String(t.name)]);
    });
    const usable = Math.max(width - 40, 160);
    let lines = 0;
    let rowTall = 0;
    let used = 0;
    for (const col of cols.values()) {
      const w = 46 + 6.4 * Math.max(...col.map((n) => n.length)); // symbol, gap, 12 px font
      if (used && used + w > usable) {
        lines += rowTall;
        rowTall = 0;
        used = 0;
      }
      used += w;
      rowTall = Math.max(rowTall, col.length);
    }
    lines += rowTall;
    b = 64 + 20 * lines + 10;
  }
  legendSigs.set(layout, sig);
  m.b = Math.max(base, b);
  layout.legend = { ...lg, yref: "container", y: 0, yanchor: "bottom", x: 0, xanchor: "left" };
  layout.height += Math.max(0, m.b - Math.max(base, 84));
}
