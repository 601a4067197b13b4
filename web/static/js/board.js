// The figure board: the figures and tables of a FigureSet in cards, each chart drawn with
// Plotly.react (plotly.js's cartesian bundle, the full one for a WebGL chart: charts.js) and
// offered as CSV.
//
// A board shows what its source gives (`show(source)`, a figures endpoint: api.js's
// figureSource): the first chart in full and the others as cards (stubs); the first is drawn
// at once, every other when its card comes near the viewport (IntersectionObserver), asked
// for then (`keys=`). A figure with an `alt` (a map's 3D surface) gets a button that draws
// the alternative in its card, asked for then; the alternatives are no cards of their own.
// The server cuts line traces to the width of the board's charts (the
// smallest and largest point of each pixel column: the card says so); a zoom fetches the
// visible range again (zoom.js), the CSV button the full data (`full=true`).

import { PLOT_CONFIG, chartLayout, decodeTrace, fitLegend, whenPlotly, whenPlotlyFull } from "./charts.js";
import { download, figureCsv, tableCsv } from "./csv.js";
import { h } from "./dom.js";
import { renderTable } from "./tables.js";
import { followZoom, unfollowZoom } from "./zoom.js";

const NEAR = "50% 0px"; // a chart is drawn when its card comes within half a screen
const slug = (s) => String(s).toLowerCase().replace(/[^a-z0-9]+/g, "-").replace(/^-|-$/g, "") || "data";
const count = (n) => Number(n).toLocaleString("en");
const setText = (el, text) => {
  if (el.textContent !== text) el.textContent = text;
};
/** Resolves once the browser has painted what is drawn so far (the next frame, then a
 * task): a chart drawn after another waits for it, so that the first is seen, and input
 * is answered, before the next one's draw. A hidden page paints no frames (and its timers
 * are slowed): it resolves at once then, or when the page is hidden meanwhile. */
const painted = () => new Promise((resolve) => {
  if (document.hidden) {
    resolve();
    return;
  }
  const done = () => {
    document.removeEventListener("visibilitychange", done);
    resolve();
  };
  document.addEventListener("visibilitychange", done);
  requestAnimationFrame(() => setTimeout(done, 0));
});

const WEBGL = new Set(["surface", "mesh3d", "scatter3d", "cone", "streamtube", "isosurface", "volume", "scattergl"]);
const usesWebGL = (f) => Boolean(f && f.figure && (f.figure.data || []).some((t) => WEBGL.has(t.type)));
// the trace types of plotly.js's cartesian bundle; a chart with any other is drawn by the full one
const CARTESIAN = new Set(["scatter", "bar", "box", "contour", "heatmap", "histogram", "histogram2d",
  "histogram2dcontour", "image", "pie", "scatterternary", "violin"]);
const needsFull = (f) => (f.figure.data || []).some((t) => !CARTESIAN.has(t.type || "scatter"));

/** Two traces' JSON alike (their typed arrays' base64 compared as strings): a trace received
 * again as it was drawn is handed to plotly as the object it already has. */
function equal(a, b) {
  if (a === b) return true;
  if (typeof a !== "object" || typeof b !== "object" || a === null || b === null) return false;
  if (Array.isArray(a) !== Array.isArray(b)) return false;
  const ka = Object.keys(a);
  if (ka.length !== Object.keys(b).length) return false;
  return ka.every((k) => equal(a[k], b[k]));
}

/** Purge a chart with the bundle that drew it. */
function purge(chart) {
  if (chart._plotly) chart._plotly.purge(chart);
  chart._plotly = null;
  chart._sent = null;
  chart._layoutSig = null;
}

/** What a card says of its chart's resolution ("" when every point is drawn). */
function resolutionNote(f) {
  const r = f.resolution;
  if (f.x_range && !f.decimated) return "Every point of the zoomed range (double-click for the whole chart).";
  if (!f.decimated || !r) return "";
  const zoom = f.x_range ? "Zoomed" : "Zoom in for every point";
  return `Drawn from ${count(r.points)} of ${count(r.full_points)} points a trace: the lowest and ` +
    `highest of each of ${r.columns} pixel columns. ${zoom}; the CSV holds every point.`;
}

/** Figures and tables of a FigureSet in cards; charts keep their element between renders
 * so that Plotly.react only updates them. */
export class Board {
  constructor(root, { prefix = "", groups = {}, noise = null } = {}) {
    this.root = root;
    this.prefix = prefix;
    this.noise = noise; // tables: numbers below round-off shown as 0 (renderTable)
    this.groups = groups; // key prefix -> label of the chooser (one chart, one WebGL context)
    this.choice = new Map();
    this.cards = new Map();
    this.data = new Map(); // card id -> the figure (or stub, or table) it shows
    this.members = new Map(); // card id of a group -> its members
    this.alts = new Map(); // key of an alternative view -> its figure (or stub)
    this.altOn = new Set(); // card ids that show their figure's alternative
    this.base = new Map(); // card id -> its figure (whose alternative it may show)
    this.seq = 0;
    this.source = null;
    this.width = 0;
    this.waiting = new Set(); // card ids to draw when near
    this.batch = new Set(); // card ids whose figures are to be asked for together
    this.observer = typeof IntersectionObserver === "function"
      ? new IntersectionObserver((entries) => this._near(entries), { rootMargin: NEAR })
      : null;
  }

  /** The width (CSS pixels) of a chart in one column of the board's grid (measured again
   * when the board's size changes). */
  chartWidth() {
    if (this.columnWidth) return this.columnWidth;
    const tracks = getComputedStyle(this.root).gridTemplateColumns || "";
    const first = parseFloat(tracks.split(" ")[0]);
    const w = Number.isFinite(first) && first > 0 ? first : this.root.clientWidth || 1000;
    this.columnWidth = Math.max(100, Math.min(8000, Math.round(w - 2))); // less the card's border
    if (!this.resized && typeof ResizeObserver === "function") {
      let seen = this.root.clientWidth;
      this.resized = new ResizeObserver(() => {
        if (this.root.clientWidth !== seen) this.columnWidth = 0; // not a change of height
        seen = this.root.clientWidth;
      });
      this.resized.observe(this.root);
    }
    return this.columnWidth;
  }

  clear(message) {
    for (const card of this.cards.values()) {
      const chart = card.querySelector(".chart");
      if (chart) {
        purge(chart);
        unfollowZoom(chart);
      }
    }
    if (this.observer) this.observer.disconnect();
    this.waiting.clear();
    this.batch.clear();
    this.cards.clear();
    this.data.clear();
    this.members.clear();
    this.alts.clear();
    this.root.replaceChildren();
    if (message) this.root.append(h("div", { class: "empty wide" }, message));
  }

  /** Ask `source` for the figures (`first` in full, the others as stubs; all in full when
   * `first` is null) at the width of the board's charts and draw them: resolves when the
   * first are drawn (then fires `rl:rendered`). `opts` go to the source (`signal`).
   * `until`: a promise of whether to draw them at all (the figures are asked for at once,
   * beside the request that tells: a job's row says whether it is of the page's kinds). */
  async show(source, { first = 1, tablesFirst = true, tag = "", opts = {}, until = null } = {}) {
    const asked = (this.asked = (this.asked || 0) + 1);
    const width = this.chartWidth();
    const answer = source({ width, first }, opts);
    whenPlotly().catch(() => {}); // compiled while the server builds the figures
    if (until) {
      answer.catch(() => {}); // a refusal of figures not to be drawn is nobody's error
      if (!(await until) || asked !== this.asked) return;
    }
    const set = await answer;
    if (asked !== this.asked) return; // a later view was asked for meanwhile
    this.source = source;
    this.width = width;
    await this.render(set, { tablesFirst, tag, eager: first ?? Infinity });
  }

  _card(id, title, thesis, wide, name) {
    let card = this.cards.get(id);
    if (!card) {
      const head = h("div", { class: "card-head" },
        h("h3", { id: `${id}-title` }),
        h("span", { class: "badge" }),
        h("button", { type: "button", class: "secondary small csv", onclick: () => this._csv(id) }, "CSV"));
      card = h("section", { class: "card", id, "aria-labelledby": `${id}-title` }, head);
      this.cards.set(id, card);
    }
    this._label(card, title, thesis);
    const csv = card.querySelector(".csv");
    const label = `Download the data of ${name} as CSV`;
    if (csv.getAttribute("aria-label") !== label) csv.setAttribute("aria-label", label);
    card.classList.toggle("wide", Boolean(wide));
    return card;
  }

  /** A card's heading and thesis badge (the DOM written only where it changes: a redraw
   * of the explorer rewrites nothing it need not lay out again). */
  _label(card, title, thesis) {
    setText(card.querySelector("h3"), title);
    const badge = card.querySelector(".badge");
    setText(badge, thesis || "");
    if (badge.hidden !== !thesis) badge.hidden = !thesis;
  }

  /** The CSV of a card: a table's rows, a chart's every point (asked for at full
   * resolution when the chart was cut to its width, sent a bundle of its lines as one
   * trace, or is not loaded yet). */
  async _csv(id) {
    const item = this.data.get(id);
    if (!item) return;
    if (item.columns) {
      download(`${slug(item.key)}.csv`, tableCsv(item));
      return;
    }
    let f = item;
    if ((f.stub || f.decimated || f.x_range || f.bundled) && this.source) {
      try {
        f = (await this.source({ full: true, keys: item.key })).figures[0];
      } catch (e) {
        this._say(id, `The CSV cannot be made: ${e.message}`);
        return;
      }
    }
    download(`${slug(f.key)}.csv`, figureCsv(f.figure));
  }

  _say(id, text) {
    const card = this.cards.get(id);
    if (!card) return;
    let note = card.querySelector(".chart-note");
    if (!note) {
      note = h("p", { class: "chart-note muted small" });
      card.querySelector(".card-head").after(note);
    }
    setText(note, text);
    if (note.hidden !== !text) note.hidden = !text;
  }

  _chooser(card, id, item) {
    let sel = card.querySelector("select.chooser");
    if (!sel) {
      sel = h("select", { class: "chooser", id: `${id}-choose`, "aria-label": this.groups[item.group] });
      sel.style.width = "auto";
      card.querySelector(".card-head").insertBefore(sel, card.querySelector(".badge"));
      sel.addEventListener("change", () => {
        const f = this.members.get(id).find((m) => m.key === sel.value);
        this.choice.set(id, f.key);
        this._show(id, this._view(id, f));
        this.waiting.delete(id);
        this._want(id);
      });
    }
    sel.replaceChildren(...item.members.map((m) =>
      h("option", { value: m.key }, m.key.slice(item.group.length).replace(/_/g, " "))));
    sel.value = this.choice.get(id);
  }

  /** What card `id` draws of figure `f`: `f`, or its alternative when the card's button
   * asks for it. */
  _view(id, f) {
    if (!f.alt || !this.altOn.has(id)) return f;
    return this.alts.get(f.alt.key) || { key: f.alt.key, title: f.title, thesis: f.thesis, stub: true, height: f.height };
  }

  /** Card `id`'s button for its figure's alternative view (`base.alt`), pressed when the
   * card shows it; none when the figure has no alternative. */
  _altButton(card, id, base) {
    let btn = card.querySelector("button.alt");
    if (!base.alt) {
      if (btn) btn.remove();
      return;
    }
    if (!btn) {
      btn = h("button", { type: "button", class: "secondary small alt", "aria-pressed": "false" });
      card.querySelector(".card-head").insertBefore(btn, card.querySelector(".csv"));
      btn.addEventListener("click", () => {
        const on = !this.altOn.has(id);
        if (on) this.altOn.add(id);
        else this.altOn.delete(id);
        btn.setAttribute("aria-pressed", String(on));
        const members = this.members.get(id);
        const shown = members ? members.find((m) => m.key === this.choice.get(id)) : this.base.get(id);
        this._show(id, this._view(id, shown));
        this.waiting.delete(id);
        this._want(id);
      });
    }
    setText(btn, base.alt.label);
    btn.setAttribute("aria-pressed", String(this.altOn.has(id)));
  }

  /** Put figure (or stub) `f` in card `id`: its title, badge and chart height. */
  _show(id, f) {
    const card = this.cards.get(id);
    this.data.set(id, f);
    this._label(card, f.title, f.thesis);
    const chart = card.querySelector(".chart");
    if (f.stub && !chart.classList.contains("js-plotly-plot")) chart.style.height = `${f.height || 420}px`;
  }

  /** Draw a FigureSet; resolves when its first `eager` charts are drawn (then fires
   * `rl:rendered`); the others are drawn when their cards come near the viewport.
   * `source`: where the set came from (the CSV's full data, zoomed ranges, stubs). */
  async render(set, { tablesFirst = true, tag = "", eager = Infinity, source = null } = {}) {
    const seq = ++this.seq;
    if (source) {
      this.source = source;
      this.width = this.chartWidth();
    }
    const order = [];
    const fills = []; // the tables' rows: below the charts, filled in once they are drawn
    const tables = (set.tables || []).map((t) => {
      const id = `${this.prefix}tbl-${slug(t.key)}`;
      this.data.set(id, t);
      const card = this._card(id, t.title, t.thesis, t.wide || t.columns.length > 6, t.title);
      let wrap = card.querySelector(".table-wrap");
      if (!wrap) {
        wrap = h("div", { class: "table-wrap" });
        card.append(wrap);
      }
      fills.push(() => {
        if (!equal(wrap._table, t)) wrap.replaceChildren(renderTable(t, { noise: this.noise }));
        wrap._table = t;
      });
      return card;
    });
    // tables above the charts are filled at once; below them, after the charts' draws,
    // which would otherwise lay the new rows out again at each of their measurements
    if (tablesFirst) fills.splice(0).forEach((fill) => fill());
    // figures whose key starts with a group's prefix share one card and a chooser
    const items = [];
    const groupOf = new Map();
    const altKeys = new Set((set.figures || []).filter((f) => f.alt).map((f) => f.alt.key));
    this.alts = new Map((set.figures || []).filter((f) => altKeys.has(f.key)).map((f) => [f.key, f]));
    for (const f of set.figures || []) {
      if (altKeys.has(f.key)) continue; // drawn in its figure's card, when asked for
      const p = Object.keys(this.groups).find((g) => f.key.startsWith(g));
      if (!p) {
        items.push(f);
        continue;
      }
      if (!groupOf.has(p)) {
        const g = { key: p.replace(/[_-]+$/, ""), group: p, members: [] };
        groupOf.set(p, g);
        items.push(g);
      }
      groupOf.get(p).members.push(f);
    }
    if (this.observer) this.observer.disconnect();
    this.waiting.clear();
    this.batch.clear();
    const now = [];
    const figs = items.map((item, k) => {
      const id = `${this.prefix}fig-${slug(item.key)}`;
      let f = item;
      if (item.group) {
        const want = this.choice.get(id);
        f = item.members.find((m) => m.key === want) || item.members[0];
        this.choice.set(id, f.key);
        this.members.set(id, item.members);
      } else {
        this.members.delete(id);
      }
      const card = this._card(id, f.title, f.thesis, Boolean(f.wide), f.title);
      let chart = card.querySelector(".chart");
      if (!chart) {
        // an interactive chart (plotly's mode bar, zoom, hover): a figure named by the card's
        // heading, not an image, whose children would be hidden from assistive technology
        chart = h("div", { class: "chart", role: "figure", id: `${id}-chart`, "aria-labelledby": `${id}-title` });
        card.append(chart);
      }
      if (item.group) this._chooser(card, id, item);
      this.base.set(id, f);
      this._altButton(card, id, f);
      this._show(id, this._view(id, f));
      if (k < eager) now.push(id);
      else this.waiting.add(id);
      return card;
    });
    order.push(...(tablesFirst ? [...tables, ...figs] : [...figs, ...tables]));
    const keep = new Set(order.map((c) => c.id));
    for (const [id, card] of this.cards) {
      if (!keep.has(id)) {
        const chart = card.querySelector(".chart");
        if (chart) {
          purge(chart);
          unfollowZoom(chart);
        }
        card.remove();
        this.cards.delete(id);
        this.data.delete(id);
        this.members.delete(id);
      }
    }
    const empty = this.root.querySelector(":scope > .empty");
    if (empty) empty.remove();
    order.forEach((card, k) => {
      if (this.root.children[k] !== card) this.root.insertBefore(card, this.root.children[k] || null);
    });
    if (!order.length) this.root.append(h("div", { class: "empty wide" }, "Nothing to show for this selection."));
    // drawn once in the document, so that each chart takes its card's width
    await Promise.all([
      this._drawAll(now.filter((id) => !this.data.get(id).stub), seq),
      ...now.filter((id) => this.data.get(id).stub).map((id) => this._want(id, seq)),
    ]);
    if (seq !== this.seq) return; // a later render took the board over meanwhile
    fills.forEach((fill) => fill());
    for (const id of this.waiting) {
      if (this.observer) this.observer.observe(this.cards.get(id));
      else this._want(id, seq);
    }
    document.body.dataset.rendered = String(Number(document.body.dataset.rendered || 0) + 1);
    document.dispatchEvent(new CustomEvent("rl:rendered", { detail: { figures: figs.length, tag } }));
  }

  _near(entries) {
    const ids = [];
    for (const e of entries) {
      const id = e.target.id;
      if (!e.isIntersecting || !this.waiting.has(id)) continue;
      this.waiting.delete(id);
      this.observer.unobserve(e.target);
      ids.push(id);
    }
    const loaded = ids.filter((id) => !this.data.get(id).stub);
    ids.filter((id) => this.data.get(id).stub).forEach((id) => this._want(id, this.seq));
    this._drawAll(loaded, this.seq);
  }

  /** Draw the charts of cards `ids` one after another, each once the one before it is
   * painted: the 2D ones first, then the WebGL ones, which take seconds each in a
   * software renderer. */
  async _drawAll(ids, seq) {
    const gl = ids.filter((id) => usesWebGL(this.data.get(id)));
    const order = [...ids.filter((x) => !gl.includes(x)), ...gl];
    for (const [k, id] of order.entries()) {
      if (k > 0) await painted();
      if (seq !== this.seq) return; // a later render took the board over meanwhile
      await this._draw(id, this.data.get(id), seq);
    }
  }

  /** Draw card `id`'s chart, asking for its figure first when the card holds a stub (the
   * stubs wanted at the same moment in one request). */
  async _want(id, seq = this.seq) {
    const f = this.data.get(id);
    if (!f) return;
    if (!f.stub) {
      await this._draw(id, f, seq);
      return;
    }
    this.batch.add(id);
    if (this.batch.size === 1) {
      this.pendingBatch = new Promise((resolve) => setTimeout(() => resolve(this._fetch(seq)), 0));
    }
    await this.pendingBatch;
  }

  async _fetch(seq) {
    const ids = [...this.batch];
    this.batch.clear();
    const keys = [...new Set(ids.map((id) => this.data.get(id).key))];
    let set;
    try {
      set = await this.source({ width: this.width, keys: keys.join(",") });
    } catch (e) {
      ids.forEach((id) => this._say(id, `This chart cannot be drawn: ${e.message}`));
      return;
    }
    if (seq !== this.seq) return; // another view was drawn meanwhile
    const byKey = new Map(set.figures.map((f) => [f.key, f]));
    for (const [id, members] of this.members) {
      this.members.set(id, members.map((m) => byKey.get(m.key) || m));
    }
    for (const k of this.alts.keys()) if (byKey.has(k)) this.alts.set(k, byKey.get(k));
    const drawn = ids.filter((id) => {
      const f = byKey.get(this.data.get(id).key);
      if (f && !this.alts.has(f.key)) this.base.set(id, f);
      if (f) this._show(id, f);
      return Boolean(f);
    });
    await this._drawAll(drawn, seq);
  }

  /** Plotly.react of figure `f` in card `id`: the traces whose JSON is that of the trace
   * already drawn in their place are handed over unchanged (plotly then has nothing to
   * update for them), and a chart whose traces and layout are all unchanged is not
   * redrawn at all. */
  async _draw(id, f, seq) {
    const card = this.cards.get(id);
    if (!card || seq !== this.seq || this.data.get(id) !== f) return;
    const chart = card.querySelector(".chart");
    const layout = chartLayout(f, chart.clientWidth || this.width, chart._legendFits);
    const sent = chart._sent || [];
    const given = f.figure.data || [];
    const data = given.map((t, k) => (sent[k] && equal(sent[k].json, t) ? sent[k].trace : decodeTrace(t)));
    const layoutSig = JSON.stringify(layout);
    const same = chart._layoutSig === layoutSig && data.length === sent.length &&
      data.every((t, k) => t === sent[k].trace);
    if (!same) {
      const P = await (needsFull(f) ? whenPlotlyFull() : whenPlotly());
      if (seq !== this.seq || this.data.get(id) !== f) return;
      if (chart._plotly && chart._plotly !== P) { // drawn by the other bundle
        purge(chart);
        unfollowZoom(chart);
      }
      if (chart.style.height !== `${layout.height}px`) chart.style.height = `${layout.height}px`;
      chart._plotly = P;
      await P.react(chart, data, layout, PLOT_CONFIG);
      await fitLegend(chart, data, layout, P);
      chart._sent = data.map((t, k) => ({ json: given[k], trace: t }));
      chart._layoutSig = layoutSig;
    }
    card.dataset.drawn = String(Math.round(performance.now())); // ms since navigation
    this._say(id, resolutionNote(f));
    if ((f.decimated || f.x_range) && this.source) {
      const source = this.source;
      followZoom(chart, {
        fetchRange: async (x0, x1) => (await source({ width: this.width, keys: f.key, x0, x1 })).figures[0],
        whole: () => f,
        drawn: (entry, err) => {
          if (err) this._say(id, `The zoomed range cannot be drawn: ${err.message}`);
          else if (entry) this._say(id, resolutionNote(entry));
          chart._sent = null; // what is drawn is no longer f
          chart._layoutSig = null;
        },
      });
    }
    chart.dispatchEvent(new CustomEvent("rl:drawn", { bubbles: true, detail: { key: f.key } }));
  }
}
