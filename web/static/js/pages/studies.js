// Studies: GET /figures/studies, grouped by study (its tables with the thesis's numbers,
// then its charts).

import { figureSource } from "../api.js";
import { Board } from "../board.js";
import { whenPlotly } from "../charts.js";
import { $, h, say } from "../dom.js";
import { busy, frame, ready } from "../frame.js";
import { params, setParams } from "../url.js";

frame("studies");

const TITLES = {
  "table-4.1": "Table 4.1 · sinusoidal back EMF",
  "table-4.2": "Table 4.2 · trapezoidal back EMF",
  "table-4.3": "Table 4.3 · the star constraint",
  "fig-4.3": "Fig. 4.3 · phase B's magnitude varies",
  "fig-4.4": "Fig. 4.4 · phase B's phase varies",
  "fig-4.5": "Fig. 4.5 · compensating one cogging harmonic",
  "fig-4.7": "Fig. 4.7 · current harmonics above the limit",
};

const study = (key) => (key.match(/^(table|fig)-\d+\.\d+/) || [key])[0];
const select = $("#study-select");
let boards = [];

async function load() {
  const name = select.value;
  setParams({ study: name });
  const msg = $("#msg");
  say(msg, "Computing the studies (the first request after a start takes a while)…", "info");
  const source = figureSource(`/figures/studies${name ? `?name=${encodeURIComponent(name)}` : ""}`);
  const root = $("#sections");
  const probe = new Board(root.appendChild(h("div", { class: "board" }))); // the charts' width
  const width = probe.chartWidth();
  probe.root.remove();
  let set;
  try {
    const answer = source({ width });
    whenPlotly().catch(() => {}); // compiled while the server computes the studies
    set = await busy(answer);
  } catch (e) {
    say(msg, e.message, "error");
    return;
  }
  say(msg, "");
  const groups = new Map();
  const add = (kind, item) => {
    const g = study(item.key);
    if (!groups.has(g)) groups.set(g, { figures: [], tables: [] });
    groups.get(g)[kind].push(item);
  };
  set.tables.forEach((t) => add("tables", { ...t, wide: true }));
  set.figures.forEach((f) => add("figures", f));
  root.replaceChildren();
  boards.forEach((b) => b.clear());
  boards = [];
  const draws = [];
  for (const [g, items] of groups) {
    const grid = h("div", { class: "board" });
    root.append(h("section", { class: "stack", "aria-labelledby": `h-${g}` },
      h("h2", { id: `h-${g}`, style: "margin:0.6rem 0 0" }, TITLES[g] || g), grid));
    // round-off shown as 0: a number below 1e-9 of its column's scale (the largest value in
    // the column, and at least 1: the tables are percentages of the reference, or amperes)
    const b = new Board(grid, { prefix: `${g}-`, noise: { rel: 1e-9, floor: 1 } });
    boards.push(b);
    // the first chart of the page at once, the others as they scroll near
    draws.push(b.render(items, { source, eager: draws.length ? 0 : 1 }));
  }
  await Promise.all(draws);
}

select.value = params().study || "";
select.addEventListener("change", load);
load().finally(ready);
