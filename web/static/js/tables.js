// Tables: a FigureSet table (with numbers below round-off shown as 0) and plain tables.

import { fmt, h } from "./dom.js";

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
