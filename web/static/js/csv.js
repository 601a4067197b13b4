// CSV: a figure's traces (plotly's typed arrays decoded) or a table as CSV, offered as a
// download.

import { DTYPES, base64Bytes } from "./charts.js";
import { h } from "./dom.js";

/** A trace's data as nested JS arrays (plotly's typed-array spec decoded). */
export function decode(v) {
  if (v && typeof v === "object" && !Array.isArray(v) && "bdata" in v) {
    const bytes = base64Bytes(v.bdata);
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
