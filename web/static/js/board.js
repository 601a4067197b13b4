// The figure board: the figures and tables of a FigureSet in cards, each chart drawn with
// Plotly.react (Plotly is the global of /static/vendor/plotly.min.js) and offered as CSV.

import { PLOT_CONFIG, chartLayout, fitLegend } from "./charts.js";
import { download, figureCsv, tableCsv } from "./csv.js";
import { h } from "./dom.js";
import { renderTable } from "./tables.js";

const slug = (s) => String(s).toLowerCase().replace(/[^a-z0-9]+/g, "-").replace(/^-|-$/g, "") || "data";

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
    this.data = new Map();
    this.seq = 0;
  }

  clear(message) {
    for (const card of this.cards.values()) {
      const chart = card.querySelector(".chart");
      if (chart && window.Plotly) Plotly.purge(chart);
    }
    this.cards.clear();
    this.data.clear();
    this.root.replaceChildren();
    if (message) this.root.append(h("div", { class: "empty wide" }, message));
  }

  _card(id, title, thesis, wide, onCsv, name) {
    let card = this.cards.get(id);
    if (!card) {
      const head = h("div", { class: "card-head" },
        h("h3", { id: `${id}-title` }),
        h("span", { class: "badge" }),
        h("button", {
          type: "button", class: "secondary small csv",
          onclick: () => onCsv(this.data.get(id)),
        }, "CSV"));
      card = h("section", { class: "card", id, "aria-labelledby": `${id}-title` }, head);
      this.cards.set(id, card);
    }
    card.querySelector("h3").textContent = title;
    const badge = card.querySelector(".badge");
    badge.textContent = thesis || "";
    badge.hidden = !thesis;
    card.querySelector(".csv").setAttribute("aria-label", `Download the data of ${name} as CSV`);
    card.classList.toggle("wide", Boolean(wide));
    return card;
  }

  _chooser(card, id, item, chart) {
    let sel = card.querySelector("select.chooser");
    if (!sel) {
      sel = h("select", { class: "chooser", id: `${id}-choose`, "aria-label": this.groups[item.group] });
      sel.style.width = "auto";
      card.querySelector(".card-head").insertBefore(sel, card.querySelector(".badge"));
      sel.addEventListener("change", () => {
        const f = sel._members.find((m) => m.key === sel.value);
        this.choice.set(id, f.key);
        this.data.set(id, f);
        card.querySelector("h3").textContent = f.title;
        const badge = card.querySelector(".badge");
        badge.textContent = f.thesis || "";
        badge.hidden = !f.thesis;
        const lay = chartLayout(f, chart.clientWidth, chart._legendFit);
        chart.style.height = `${lay.height}px`;
        const data = f.figure.data || [];
        Plotly.react(chart, data, lay, PLOT_CONFIG).then(() => fitLegend(chart, data, lay));
      });
    }
    sel._members = item.members;
    sel.replaceChildren(...item.members.map((m) =>
      h("option", { value: m.key }, m.key.slice(item.group.length).replace(/_/g, " "))));
    sel.value = this.choice.get(id);
  }

  /** Draw a FigureSet; resolves when every chart is drawn (then fires `rl:rendered`). */
  async render(set, { tablesFirst = true, tag = "" } = {}) {
    const seq = ++this.seq;
    const order = [];
    const tables = (set.tables || []).map((t) => {
      const id = `${this.prefix}tbl-${slug(t.key)}`;
      this.data.set(id, t);
      const card = this._card(id, t.title, t.thesis, t.wide || t.columns.length > 6, (tt) =>
        download(`${slug(tt.key)}.csv`, tableCsv(tt)), t.title);
      let wrap = card.querySelector(".table-wrap");
      if (!wrap) {
        wrap = h("div", { class: "table-wrap" });
        card.append(wrap);
      }
      wrap.replaceChildren(renderTable(t, { noise: this.noise }));
      return card;
    });
    const draws = [];
    // figures whose key starts with a group's prefix share one card and a chooser
    const items = [];
    const groupOf = new Map();
    for (const f of set.figures || []) {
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
    const figs = items.map((item) => {
      const id = `${this.prefix}fig-${slug(item.key)}`;
      let f = item;
      if (item.group) {
        const want = this.choice.get(id);
        f = item.members.find((m) => m.key === want) || item.members[0];
        this.choice.set(id, f.key);
      }
      this.data.set(id, f);
      const card = this._card(id, f.title, f.thesis, Boolean(f.wide), (ff) =>
        download(`${slug(ff.key)}.csv`, figureCsv(ff.figure)), f.title);
      let chart = card.querySelector(".chart");
      if (!chart) {
        // an interactive chart (plotly's mode bar, zoom, hover): a figure named by the card's
        // heading, not an image, whose children would be hidden from assistive technology
        chart = h("div", { class: "chart", role: "figure", id: `${id}-chart`, "aria-labelledby": `${id}-title` });
        card.append(chart);
      }
      if (item.group) this._chooser(card, id, item, chart);
      const wide = Boolean(f.wide) || window.innerWidth < 900;
      const layout = chartLayout(f, (this.root.clientWidth || 1000) / (wide ? 1 : 2), chart._legendFit);
      chart.style.height = `${layout.height}px`;
      draws.push([chart, f.figure.data || [], layout]);
      return card;
    });
    order.push(...(tablesFirst ? [...tables, ...figs] : [...figs, ...tables]));
    const keep = new Set(order.map((c) => c.id));
    for (const [id, card] of this.cards) {
      if (!keep.has(id)) {
        const chart = card.querySelector(".chart");
        if (chart) Plotly.purge(chart);
        card.remove();
        this.cards.delete(id);
        this.data.delete(id);
      }
    }
    const empty = this.root.querySelector(":scope > .empty");
    if (empty) empty.remove();
    order.forEach((card, k) => {
      if (this.root.children[k] !== card) this.root.insertBefore(card, this.root.children[k] || null);
    });
    if (!order.length) this.root.append(h("div", { class: "empty wide" }, "Nothing to show for this selection."));
    // drawn once in the document, so that each chart takes its card's width
    await Promise.all(draws.map(([chart, data, layout]) => Plotly.react(chart, data, layout, PLOT_CONFIG)));
    await Promise.all(draws.map(([chart, data, layout]) => fitLegend(chart, data, layout)));
    if (seq === this.seq) {
      document.body.dataset.rendered = String(Number(document.body.dataset.rendered || 0) + 1);
      document.dispatchEvent(new CustomEvent("rl:rendered", { detail: { figures: figs.length, tag } }));
    }
  }
}
