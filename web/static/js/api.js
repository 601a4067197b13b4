// The API client: JSON requests on /api/v1 with the API's own error messages, paged lists,
// the token asked for when the server wants one, a motor choice as request fields.

import { $, h } from "./dom.js";

export const API = "/api/v1";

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

/** fetch on the API: JSON in and out; an ApiError carrying the API's message otherwise.
 * `signal` (an AbortController's) cancels the request: it then rejects with the AbortError. */
export async function api(path, { method = "GET", body, form, headers = {}, cache, signal } = {}) {
  const opts = { method, headers: { Accept: "application/json", ...headers } };
  if (cache) opts.cache = cache;
  if (signal) opts.signal = signal;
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
    if (e.name === "AbortError") throw e;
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

/** A motor choice as the API's body fields: `{motor: {preset}}` or `{motor_id}`. */
export function motorBody(choice) {
  return /^\d+$/.test(String(choice)) ? { motor_id: Number(choice) } : { motor: { preset: choice } };
}

/** A figures endpoint as a board's source: `source(query, opts)` asks `path` for the figures
 * that `query` names (width, first, keys, full, x0, x1: see docs/dashboard.md), with the body
 * `body` when it is a POST. */
export function figureSource(path, { method = "GET", body } = {}) {
  return (query = {}, opts = {}) => {
    const q = new URLSearchParams();
    for (const [k, v] of Object.entries(query)) {
      if (v !== undefined && v !== null && v !== "") q.set(k, String(v));
    }
    const sep = path.includes("?") ? "&" : "?";
    const s = q.toString();
    return api(`${path}${s ? sep + s : ""}`, { method, body, ...opts });
  };
}
