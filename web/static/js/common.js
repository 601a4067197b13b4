// What every page of the dashboard shares: the API client, the page frame, the URL state,
// the figure board (Plotly.react + CSV downloads) and job following (server-sent events).
// Plain ES modules: no build step; Plotly is the global of /static/vendor/plotly.min.js.

export const API = "/api/v1";

const PAGES = [
  ["", "Home"],
  ["motor", "Motor"],
  ["explorer", "Method explorer"],
  ["studies", "Studies"],
  ["jobs", "Jobs"],
  ["run", "Run"],
  ["campaign", "Campaign"],
  ["calibration", "Calibration"],
  ["sensitivity", "Sensitivity"],
  ["production", "Production"],
  ["compare", "Compare"],
];

/** Where each finished job kind is shown. */
export const RESULT_PAGE = {
  rig: "run",
  campaign: "campaign",
  tolerance: "campaign",
  sensitivity: "sensitivity",
  production: "production",
  calibration: "calibration",
  study: "studies",
};

// ------------------------------------------------------------------------------ DOM

/** `h("div", {class: "x", onclick: f}, child, "text")`: an element. */
export function h(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (v === undefined || v === null || v === false) continue;
    if (k.startsWith("on") && typeof v === "function") e.addEventListener(k.slice(2), v);
    else if (k === "class") e.className = v;
    else if (k === "dataset") Object.assign(e.dataset, v);
    else if (k === "text") e.textContent = v;
    else if (v === true) e.setAttribute(k, "");
    else e.setAttribute(k, String(v));
  }
  for (const c of children.flat()) {
    if (c === undefined || c === null || c === false) continue;
    e.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
  return e;
}

export const $ = (sel, root = document) => root.querySelector(sel);
export const $$ = (sel, root = document) => Array.from(root.querySelectorAll(sel));

/** A number for people: integers (seeds, ids, counts) in full, so that they can be copied;
 * other numbers with 4 significant digits, in exponent form only when very small or large. */
export function fmt(v, digits = 4) {
  if (v === null || v === undefined) return "–";
  if (typeof v === "boolean") return v ? "yes" : "no";
  if (typeof v !== "number") return String(v);
  if (!Number.isFinite(v)) return "–";
  if (Number.isSafeInteger(v)) return String(v);
  const a = Math.abs(v);
  if (a !== 0 && (a < 1e-3 || a >= 1e6)) return v.toExponential(digits - 1);
  return String(Number(v.toPrecision(digits)));
}

export function debounce(fn, ms) {
  let t = null;
  const d = (...args) => {
    clearTimeout(t);
    t = setTimeout(() => fn(...args), ms);
  };
  d.flush = (...args) => {
    clearTimeout(t);
    fn(...args);
  };
  return d;
}

/** Show `text` in a message element (`kind`: error, info, ok); empty text hides it. */
export function say(el, text, kind = "info") {
  if (!el) return;
  el.className = `msg ${kind}`;
  el.setAttribute("role", kind === "error" ? "alert" : "status");
  el.textContent = text || "";
}

// ------------------------------------------------------------------------------ API

export class ApiError extends Error {
  constructor(status, message, body) {
    super(message);
    this.status = status;
    this.body = body;
  }
}

/** The message of an API error body: FastAPI's `detail` (text or field errors). */
export function errorText(body, status) {
  const d = body && typeof body === "object" ? body.detail : null;
  if (typeof d === "string") return d;
  if (Array.isArray(d)) {
    return d
      .map((e) => {
        const loc = (e.loc || []).filter((x) => x !== "body" && x !== "params").join(".");
        return loc ? `${loc}: ${e.msg}` : e.msg;
      })
      .join("; ");
  }
  if (typeof body === "string" && body) return body.slice(0, 300);
  return `the server answered ${status}`;
}

function token() {
  try {
    return localStorage.getItem("ripplelab.token") || "";
  } catch {
    return "";
  }
}

/** fetch on the API: JSON in and out; an ApiError carrying the API's message otherwise. */
export async function api(path, { method = "GET", body, form, headers = {}, cache } = {}) {
  const opts = { method, headers: { Accept: "application/json", ...headers } };
  if (cache) opts.cache = cache;
  if (method !== "GET" && token()) opts.headers.Authorization = `Bearer ${token()}`;
  if (form) opts.body = form;
  else if (body !== undefined) {
    opts.headers["Content-Type"] = "application/json";
    opts.body = JSON.stringify(body);
  }
  let r;
  try {
    r = await fetch(API + path, opts);
  } catch (e) {
    throw new ApiError(0, `the server cannot be reached (${e.message})`, null);
  }
  const text = await r.text();
  let data = text;
  try {
    data = text ? JSON.parse(text) : null;
  } catch {
    /* not JSON: keep the text */
  }
  if (!r.ok) {
    if (r.status === 401) askToken();
    throw new ApiError(r.status, errorText(data, r.status), data);
  }
  return data;
}

/** All rows of a paged list endpoint (`{data, count}`), newest first where it sorts. */
export async function list(path, limit = 200) {
  const sep = path.includes("?") ? "&" : "?";
  const r = await api(`${path}${sep}limit=${limit}`);
  return r.data || [];
}

function askToken() {
  if ($("#token-form")) return;
  const input = h("input", { id: "token-input", type: "password", autocomplete: "off" });
  const f = h(
    "form",
    { id: "token-form", class: "panel", style: "margin-bottom:1rem" },
    h("div", { class: "field" },
      h("label", { for: "token-input" }, "API token (RIPPLELAB_TOKEN of this server)"),
      input,
      h("span", { class: "help" }, "Kept in this browser's local storage; sent on requests that change data.")),
    h("button", { type: "submit" }, "Save token"),
  );
  f.addEventListener("submit", (ev) => {
    ev.preventDefault();
    localStorage.setItem("ripplelab.token", input.value.trim());
    f.remove();
  });
  $("main").prepend(f);
  input.focus();
}

// ------------------------------------------------------------------------------ page frame

/** Header with the navigation; `active` is the page's path name ("" for home). */
export function frame(active) {
  const nav = h(
    "nav",
    { "aria-label": "Pages" },
    h("ul", {}, PAGES.map(([path, label]) =>
      h("li", {}, h("a", { href: `/${path}`, "aria-current": path === active ? "page" : null }, label)))),
  );
  const bar = h(
    "header",
    { class: "topbar" },
    h("a", { class: "brand", href: "/" }, "ripple", h("span", {}, "lab")),
    nav,
    h("span", { id: "busy", class: "spinner", role: "img", "aria-label": "loading" }),
    h("a", { class: "apidocs", href: "/docs", title: "API docs (Swagger UI)" }, "API", h("span", { class: "long" }, " docs")),
  );
  document.body.prepend(bar);
  const cur = nav.querySelector('[aria-current="page"]');
  if (cur && nav.scrollWidth > nav.clientWidth) {
    // the tab's place in the scrolling nav (offsetLeft counts from the header, brand
    // included), centred in the nav's visible width
    const left = cur.getBoundingClientRect().left - nav.getBoundingClientRect().left + nav.scrollLeft;
    nav.scrollLeft = Math.max(0, left - (nav.clientWidth - cur.offsetWidth) / 2);
  }
}

/** Mark the page's first view as drawn (or refused): `body[data-ready="1"]`, `rl:ready`. */
export function ready() {
  if (document.body.dataset.ready === "1") return;
  document.body.dataset.ready = "1";
  document.dispatchEvent(new Event("rl:ready"));
}

let busyCount = 0;
/** Mark the page busy while `promise` runs (the spinner in the header). */
export async function busy(promise) {
  busyCount += 1;
  document.body.dataset.busy = "1";
  try {
    return await promise;
  } finally {
    busyCount -= 1;
    if (busyCount === 0) document.body.dataset.busy = "0";
  }
}

// ------------------------------------------------------------------------------ URL state

/** The query string as an object of strings. */
export function params() {
  return Object.fromEntries(new URLSearchParams(location.search));
}

/** Put `state` in the query string (empty values dropped), so a link reproduces the view. */
export function setParams(state, { push = false } = {}) {
  const q = new URLSearchParams();
  for (const [k, v] of Object.entries(state)) {
    if (v === undefined || v === null || v === "" || (Array.isArray(v) && !v.length)) continue;
    q.set(k, Array.isArray(v) ? v.join(",") : String(v));
  }
  const s = q.toString();
  const url = `${location.pathname}${s ? `?${s}` : ""}`;
  if (url === `${location.pathname}${location.search}`) return;
  if (push) history.pushState(null, "", url);
  else history.replaceState(null, "", url);
}

export const csvList = (s) => (s ? String(s).split(",").map((x) => x.trim()).filter(Boolean) : []);

// ------------------------------------------------------------------------------ typed arrays

const DTYPES = {
  f8: Float64Array, f4: Float32Array, i4: Int32Array, i2: Int16Array, i1: Int8Array,
  u4: Uint32Array, u2: Uint16Array, u1: Uint8Array, u1c: Uint8ClampedArray,
};

/** A trace's data as nested JS arrays (plotly's typed-array spec decoded). */
export function decode(v) {
  if (v && typeof v === "object" && !Array.isArray(v) && "bdata" in v) {
    const bin = atob(v.bdata);
    const bytes = new Uint8Array(bin.length);
    for (let k = 0; k < bin.length; k += 1) bytes[k] = bin.charCodeAt(k);
    const T = DTYPES[(v.dtype || "f8").replace(/^[<>|=]/, "")] || Float64Array;
    const flat = Array.from(new T(bytes.buffer));
    const shape = typeof v.shape === "string" ? v.shape.split(",").map(Number) : v.shape;
    if (shape && shape.length === 2) {
      const [n, m] = shape;
      return Array.from({ length: n }, (_, i) => flat.slice(i * m, (i + 1) * m));
    }
    return flat;
  }
  return v;
}

// ------------------------------------------------------------------------------ CSV

function csvCell(v) {
  if (v === undefined || v === null) return "";
  if (typeof v === "number") return Number.isFinite(v) ? String(v) : "";
  const s = String(v);
  return /[",\n]/.test(s) ? `"${s.replace(/"/g, '""')}"` : s;
}

const csvRows = (rows) => rows.map((r) => r.map(csvCell).join(",")).join("\n") + "\n";

function axisTitle(layout, axisRef, fallback) {
  const name = `${axisRef[0]}axis${axisRef.slice(1)}`;
  const ax = (layout || {})[name] || (layout.scene || {})[`${axisRef[0]}axis`] || {};
  const t = ax.title;
  const text = typeof t === "string" ? t : t && t.text;
  return text ? String(text).replace(/<[^>]+>/g, "") : fallback;
}

/** The data of a figure's traces as CSV: a column per trace and coordinate (its name and the
 * axis title in the header), or for gridded traces (surface, contour, heatmap) rows of
 * trace, x, y, z. */
export function figureCsv(figure) {
  const traces = figure.data || [];
  const layout = figure.layout || {};
  const gridded = traces.some((t) => Array.isArray(decode(t.z)) && Array.isArray(decode(t.z)[0]));
  if (gridded) {
    const rows = [["trace", "x", "y", "z"]];
    traces.forEach((t, k) => {
      const name = t.name || `trace ${k + 1}`;
      const z = decode(t.z);
      const x = decode(t.x);
      const y = decode(t.y);
      if (Array.isArray(z) && Array.isArray(z[0])) {
        z.forEach((zr, i) => zr.forEach((zv, j) => {
          const xv = Array.isArray(x) ? (Array.isArray(x[0]) ? x[i][j] : x[j]) : j;
          const yv = Array.isArray(y) ? (Array.isArray(y[0]) ? y[i][j] : y[i]) : i;
          rows.push([name, xv, yv, zv]);
        }));
      } else {
        const n = Math.max((x || []).length || 0, (y || []).length || 0);
        for (let i = 0; i < n; i += 1) rows.push([name, x ? x[i] : i, y ? y[i] : "", z ? z[i] : ""]);
      }
    });
    return csvRows(rows);
  }
  const cols = [];
  traces.forEach((t, k) => {
    const name = t.name || `trace ${k + 1}`;
    const xa = t.xaxis || "x";
    const ya = t.yaxis || "y";
    for (const [key, ref] of [["x", xa], ["y", ya], ["z", "z"]]) {
      let v = decode(t[key]);
      if ((v === undefined || v === null) && key !== "z" && t[`${key}0`] !== undefined) {
        // an evenly spaced coordinate (plotly's x0, dx): its values beside the other one's
        const other = decode(t[key === "x" ? "y" : "x"]) || [];
        const d = t[`d${key}`] ?? 1;
        v = Array.from({ length: other.length || 0 }, (_, i) => t[`${key}0`] + i * d);
      }
      if (v === undefined || v === null) continue;
      if (!Array.isArray(v)) v = [v];
      cols.push({ head: `${name}: ${axisTitle(layout, ref, key)}`, v });
    }
    if (t.type === "bar" && t.orientation === "h") cols.slice(-2).reverse();
  });
  const n = Math.max(0, ...cols.map((c) => c.v.length));
  const rows = [cols.map((c) => c.head)];
  for (let i = 0; i < n; i += 1) rows.push(cols.map((c) => c.v[i]));
  return csvRows(rows);
}

export const tableCsv = (t) => csvRows([t.columns, ...t.rows]);

/** Offer `text` as a file download. */
export function download(filename, text, type = "text/csv") {
  const url = URL.createObjectURL(new Blob([text], { type }));
  const a = h("a", { href: url, download: filename, style: "display:none" });
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 1000);
}

const slug = (s) => String(s).toLowerCase().replace(/[^a-z0-9]+/g, "-").replace(/^-|-$/g, "") || "data";

// ------------------------------------------------------------------------------ the board

const PLOT_CONFIG = {
  responsive: true,
  displaylogo: false,
  modeBarButtonsToRemove: ["lasso2d", "select2d"],
};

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
        chart.setAttribute("aria-label", f.title);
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
        chart = h("div", { class: "chart", role: "img", id: `${id}-chart` });
        card.append(chart);
      }
      if (item.group) this._chooser(card, id, item, chart);
      chart.setAttribute("aria-label", f.title);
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

/** A figure's layout for its card: the card's heading carries the title, the width follows
 * the card. */
function chartLayout(f, width = 0, fit = null) {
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
function fitLegend(chart, data, layout) {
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

/** The round-off limit of each column of `rows`: `rel` times the column's scale (its largest
 * magnitude, and at least `floor`); 0 where no limit applies. */
export function noiseLimits(rows, { rel = 1e-9, floor = 0 } = {}) {
  const n = Math.max(0, ...rows.map((r) => r.length));
  return Array.from({ length: n }, (_, k) => {
    let scale = floor;
    for (const r of rows) {
      const v = r[k];
      if (typeof v === "number" && Number.isFinite(v)) scale = Math.max(scale, Math.abs(v));
    }
    return rel * scale;
  });
}

/** A FigureSet table as an HTML table. `noise` ({rel, floor}, see noiseLimits): numbers below
 * their column's round-off limit are shown as 0 (the value itself in the cell's title);
 * `t.rowTitles` (optional) are the row headers' titles. */
export function renderTable(t, { noise = null } = {}) {
  const isText = (v) => typeof v === "string" || typeof v === "boolean";
  const limits = noise ? noiseLimits(t.rows, noise) : [];
  const cell = (v, k) => {
    const tiny = typeof v === "number" && v !== 0 && k > 0 && Math.abs(v) < (limits[k] || 0);
    return tiny ? { text: "0", title: `${v} (round-off: 0 to machine precision)` } : { text: fmt(v), title: null };
  };
  return h("table", { class: "data" },
    h("thead", {}, h("tr", {}, t.columns.map((c, k) =>
      h("th", { scope: "col", class: k > 0 && t.rows.length && isText(t.rows[0][k]) ? "text" : null }, c)))),
    h("tbody", {}, t.rows.map((r, i) => h("tr", {}, r.map((v, k) => {
      const c = cell(v, k);
      const title = k === 0 && t.rowTitles ? t.rowTitles[i] : c.title;
      return h(k === 0 ? "th" : "td", {
        scope: k === 0 ? "row" : null, class: k > 0 && isText(v) ? "text" : null, title,
      }, c.text);
    })))));
}

/** A plain table (columns, rows of cells or nodes). */
export function simpleTable(columns, rows, { caption } = {}) {
  return h("table", { class: "data" },
    caption ? h("caption", { class: "muted small", style: "text-align:left" }, caption) : null,
    h("thead", {}, h("tr", {}, columns.map((c) => h("th", { scope: "col" }, c)))),
    h("tbody", {}, rows.map((r) => h("tr", {}, r.map((v) => h("td", {}, v instanceof Node ? v : fmt(v)))))));
}

// ------------------------------------------------------------------------------ jobs

export const FINAL = ["succeeded", "failed", "cancelled"];

/** A progress bar element for a job (role progressbar, 0-100). */
export function progressBar(job) {
  const pct = Math.max(0, Math.min(100, Number(job.progress) || 0));
  const fill = h("span", { style: `width:${pct}%` });
  return h("div", {
    class: `bar ${job.state}`,
    role: "progressbar",
    "aria-valuemin": 0,
    "aria-valuemax": 100,
    "aria-valuenow": Math.round(pct * 10) / 10,
    "aria-label": `job ${job.id} progress`,
  }, fill);
}

export function updateBar(bar, job) {
  const pct = Math.max(0, Math.min(100, Number(job.progress) || 0));
  bar.className = `bar ${job.state}`;
  bar.setAttribute("aria-valuenow", String(Math.round(pct * 10) / 10));
  bar.firstChild.style.width = `${pct}%`;
}

/** Follow a job over its server-sent events; `onUpdate(job)` at every change. Resolves with
 * the finished job. Falls back to polling when the stream drops. */
export function follow(jobId, onUpdate) {
  return new Promise((resolve) => {
    let last = null;
    let done = false;
    const finish = async () => {
      if (done) return;
      done = true;
      try {
        last = await api(`/jobs/${jobId}`);
        onUpdate(last);
      } catch {
        /* keep the last event */
      }
      resolve(last);
    };
    const poll = async () => {
      while (!done) {
        try {
          last = await api(`/jobs/${jobId}`);
          onUpdate(last);
          if (FINAL.includes(last.state)) return finish();
        } catch {
          /* try again */
        }
        await new Promise((r) => setTimeout(r, 500));
      }
    };
    const es = new EventSource(`${API}/jobs/${jobId}/events`);
    let ended = false;
    es.addEventListener("progress", (ev) => {
      last = JSON.parse(ev.data);
      onUpdate(last);
    });
    es.addEventListener("end", () => {
      // the server closes the stream after `end`: let it, then stop the reconnection
      ended = true;
      finish();
      setTimeout(() => es.close(), 2000);
    });
    es.onerror = () => {
      es.close();
      if (!ended && !done) poll();
    };
  });
}

export function duration(job) {
  const start = job.started_at ? Date.parse(job.started_at + (job.started_at.endsWith("Z") ? "" : "Z")) : null;
  if (!start) return "–";
  const endIso = job.finished_at;
  const end = endIso ? Date.parse(endIso + (endIso.endsWith("Z") ? "" : "Z")) : Date.now();
  const s = Math.max(0, (end - start) / 1000);
  if (s < 60) return `${s.toFixed(s < 10 ? 1 : 0)} s`;
  const m = Math.floor(s / 60);
  return `${m} min ${Math.round(s - 60 * m)} s`;
}

export function when(iso) {
  if (!iso) return "–";
  const d = new Date(iso + (iso.endsWith("Z") || iso.includes("+") ? "" : "Z"));
  return d.toLocaleString(undefined, { month: "short", day: "numeric", hour: "2-digit", minute: "2-digit", second: "2-digit" });
}

/** One line naming a job for a picker. */
export function jobLabel(j, withState = true) {
  const p = j.params || {};
  const bits = [];
  if (p.method) bits.push(String(p.method).toUpperCase());
  if (typeof p.tau_ref === "number") bits.push(`${p.tau_ref} Nm`);
  if (p.f_hz !== undefined) bits.push(`${p.f_hz} Hz`);
  if (p.name && p.name !== j.kind) bits.push(p.name);
  if (p.draws !== undefined) bits.push(`${p.draws} rigs`);
  return `#${j.id} ${j.kind}${bits.length ? ` · ${bits.join(" · ")}` : ""}${withState ? ` (${j.state})` : ""}`;
}

/** Fill a select with options [value, label]; keeps `value` selected when present. */
export function fillSelect(select, options, value) {
  select.replaceChildren(...options.map(([v, label]) => h("option", { value: v }, label)));
  if (value !== undefined && value !== null && options.some(([v]) => String(v) === String(value))) {
    select.value = String(value);
  }
}

/** The motors a page may pick: presets (`cdu`) and stored motors (their id). */
export async function motorChoices() {
  const [presets, stored] = await Promise.all([api("/motors/presets"), list("/motors")]);
  return [
    ...presets.data.map((p) => [p, `${p} (preset)`]),
    ...stored.map((m) => [String(m.id), `#${m.id} ${m.name} · ${m.pole_pairs} pole pairs · ${m.encoder_states} states`]),
  ];
}

/** A motor choice as the API's body fields: `{motor: {preset}}` or `{motor_id}`. */
export function motorBody(choice) {
  return /^\d+$/.test(String(choice)) ? { motor_id: Number(choice) } : { motor: { preset: choice } };
}
