// Jobs: the list (state, kind, progress, duration, cancel) with filters, and a form per job
// kind generated from GET /jobs/kinds. Active jobs follow their server-sent events.

import { api } from "../api.js";
import { $, fillSelect, h, say } from "../dom.js";
import { frame, ready } from "../frame.js";
import { FINAL, duration, follow, progressBar, updateBar, when } from "../jobs.js";
import { PAGES, PAGE_KINDS, RESULT_PAGE } from "../site.js";
import { csvList, params, setParams } from "../url.js";
import { clearFieldError, errorWords, showFieldError } from "../fielderrors.js";
import { buildForm } from "../schemaform.js";

frame("jobs");

const STATES = ["queued", "running", "succeeded", "failed", "cancelled"];
const MAX_STREAMS = 3; // server-sent event streams at once (the browser has 6 connections a host)
const rows = new Map(); // job id -> {tr, job}
const streams = new Set();
let kinds = [];
let form = null;
let submitted = null; // the job submitted from the form: its state is told under Submit

const q = params();
const filter = { state: new Set(csvList(q.state)), kind: q.kind || "" };

// ---------------------------------------------------------------- filters

const stateBox = $("#state-filter");
for (const s of STATES) {
  const cb = h("input", { type: "checkbox", id: `st-${s}`, value: s });
  cb.checked = filter.state.has(s);
  cb.addEventListener("change", () => {
    if (cb.checked) filter.state.add(s);
    else filter.state.delete(s);
    syncUrl();
    refresh(true);
  });
  stateBox.append(h("label", { class: "check", for: cb.id }, cb, s));
}
$("#kind-filter").addEventListener("change", (ev) => {
  filter.kind = ev.target.value;
  syncUrl();
  refresh(true);
});

function syncUrl() {
  setParams({ state: [...filter.state], kind: filter.kind, new: $("#kind").value });
}

// ---------------------------------------------------------------- the list

function actions(job) {
  const out = [];
  if (!FINAL.includes(job.state)) {
    out.push(h("button", {
      type: "button", class: "danger small", "aria-label": `Cancel job ${job.id}`,
      onclick: (ev) => cancel(job.id, ev.currentTarget),
    }, "Cancel"));
  }
  const page = RESULT_PAGE[job.kind];
  if (job.state === "succeeded" && page) {
    out.push(h("a", { class: "button secondary small", href: `/${page}?job=${job.id}` }, "View"));
  }
  return out;
}

function cells(job) {
  const msg = job.state === "failed" && job.error ? job.error : job.message;
  return [
    h("th", { scope: "row" }, `#${job.id}`),
    h("td", { class: "text" }, job.kind),
    h("td", { class: "text" }, h("span", { class: `state ${job.state}` }, job.state)),
    h("td", { class: "text" }, progressBar(job), h("span", { class: "small muted pct" }, `${Math.round(job.progress)} %`)),
    h("td", { class: "text small message", title: msg || null }, h("span", {}, msg || "")),
    h("td", { class: "small" }, when(job.created_at)),
    h("td", { class: "small dur" }, duration(job)),
    h("td", { class: "text" }, h("div", { class: "actions" }, actions(job))),
  ];
}

/** A job's new state: a full job from the list, or a progress event (id, state, progress,
 * message only), merged into what the row knows. */
function update(event) {
  if (submitted && event.id === submitted.id) tellSubmitted(event);
  const r = rows.get(event.id);
  if (!r) return;
  const before = r.job;
  const job = { ...before, ...event };
  r.job = job;
  const tr = r.tr;
  tr.dataset.state = job.state;
  if (before.state !== job.state || before.message !== job.message || before.error !== job.error) {
    tr.replaceChildren(...cells(job));
    return;
  }
  updateBar(tr.querySelector(".bar"), job);
  tr.querySelector(".pct").textContent = `${Math.round(job.progress)} %`;
  tr.querySelector(".dur").textContent = duration(job);
}

function stream(job) {
  if (FINAL.includes(job.state) || streams.has(job.id) || streams.size >= MAX_STREAMS) return;
  streams.add(job.id);
  follow(job.id, update).then(() => {
    streams.delete(job.id);
    refresh();
  });
}

let listing = null;
async function refresh(reset = false) {
  if (listing) return listing;
  listing = (async () => {
    const qs = new URLSearchParams({ limit: "100" });
    for (const s of filter.state) qs.append("state", s);
    if (filter.kind) qs.set("kind", filter.kind);
    try {
      const page = await api(`/jobs?${qs}`, { cache: "no-cache" });
      render(page, reset);
    } catch (e) {
      say($("#list-msg"), e.message, "error");
    }
  })();
  try {
    await listing;
  } finally {
    listing = null;
  }
}

function render(page, reset) {
  const body = $("#jobs tbody");
  if (reset) {
    body.replaceChildren();
    rows.clear();
  }
  $("#count").textContent = `(${page.count})`;
  const seen = new Set();
  page.data.forEach((job, k) => {
    seen.add(job.id);
    let r = rows.get(job.id);
    if (!r) {
      const tr = h("tr", { dataset: { jobId: job.id, state: job.state } }, cells(job));
      r = { tr, job };
      rows.set(job.id, r);
    } else if (!streams.has(job.id)) {
      update(job);
    }
    if (body.children[k] !== r.tr) body.insertBefore(r.tr, body.children[k] || null);
  });
  for (const [id, r] of rows) {
    if (!seen.has(id)) {
      r.tr.remove();
      rows.delete(id);
    }
  }
  if (!page.data.length) say($("#list-msg"), "No job matches these filters.", "info");
  else say($("#list-msg"), "");
  page.data.filter((j) => !FINAL.includes(j.state)).slice(0, MAX_STREAMS).forEach(stream);
}

async function cancel(id, button) {
  button.disabled = true;
  try {
    update(await api(`/jobs/${id}/cancel`, { method: "POST" }));
  } catch (e) {
    say($("#list-msg"), e.message, "error");
  } finally {
    button.disabled = false;
  }
}

// ---------------------------------------------------------------- the forms

/** The message under Submit follows the submitted job's state (queued, running, done). */
function tellSubmitted(event) {
  const job = { ...submitted, ...event };
  if (submitted.told && job.state === submitted.state && (job.error || null) === (submitted.error || null)) return;
  submitted = { ...job, told: true };
  const msg = $("#submit-msg");
  const page = RESULT_PAGE[job.kind];
  if (job.state === "queued") say(msg, `Job #${job.id} queued.`, "ok");
  else if (job.state === "running") say(msg, `Job #${job.id} running.`, "info");
  else if (job.state === "succeeded") {
    say(msg, `Job #${job.id} succeeded.`, "ok");
    if (page) msg.append(" ", h("a", { href: `/${page}?job=${job.id}` }, "View its results"));
  } else if (job.state === "failed") {
    say(msg, `Job #${job.id} failed${job.error ? `: ${job.error}` : "."}`, "error");
  } else say(msg, `Job #${job.id} ${job.state}.`, "info");
}

function showKind(name) {
  const kind = kinds.find((k) => k.name === name) || kinds[0];
  if (!kind) return;
  $("#kind").value = kind.name;
  $("#kind-help").replaceChildren(h("code", {}, kind.name), `: ${kind.description}`);
  form = buildForm($("#kind-fields"), kind);
  say($("#submit-msg"), "");
}

$("#kind").addEventListener("change", (ev) => {
  showKind(ev.target.value);
  syncUrl();
});

$("#new-job").addEventListener("submit", async (ev) => {
  ev.preventDefault();
  const msg = $("#submit-msg");
  let body;
  form.clearErrors();
  clearFieldError($("#seed"));
  try {
    body = { kind: $("#kind").value, params: form.read() };
  } catch (e) {
    say(msg, e.message, "error");
    return;
  }
  const seed = $("#seed").value.trim();
  if (seed) body.seed = Number(seed);
  $("#submit").disabled = true;
  try {
    const job = await api("/jobs", { method: "POST", body });
    submitted = { ...job, told: false };
    tellSubmitted(job);
    await refresh();
    stream(job);
  } catch (e) {
    say(msg, refusal(e), "error");
    // the first marked field comes into view (the side panel may scroll), else the summary
    const bad = $("#new-job [aria-invalid='true']");
    if (bad) {
      bad.scrollIntoView({ block: "center" });
      bad.focus({ preventScroll: true });
    } else msg.scrollIntoView({ block: "nearest" });
  } finally {
    $("#submit").disabled = false;
  }
});

/** A refused submission: each field error (FastAPI's 422 `detail`, its `loc` naming the
 * field) beside its field, and a summary of them all for under Submit. */
function refusal(e) {
  const detail = e.body && Array.isArray(e.body.detail) ? e.body.detail : null;
  if (!detail) return e.message;
  const { shown, unmatched } = form.showErrors(detail.filter((d) => (d.loc || [])[1] === "params"));
  for (const d of detail) {
    const loc = d.loc || [];
    if (loc[1] === "params") continue;
    if (loc[1] === "seed") {
      showFieldError($("#seed"), errorWords(d));
      shown.push(`Seed (seed): ${errorWords(d)}`);
    } else {
      unmatched.push(loc.length > 1 ? `${loc.slice(1).join(".")}: ${errorWords(d)}` : errorWords(d));
    }
  }
  const n = shown.length;
  const head = n ? `Not submitted: correct the field${n > 1 ? "s" : ""} marked above.` : "Not submitted.";
  return `${head} ${[...shown, ...unmatched].join("; ")}`;
}

/** The form shown first: the kind submitted by the first result page after Jobs in the
 * navigation (the workflow's next step), else the first kind. */
function firstKind() {
  const here = PAGES.findIndex(([p]) => p === "jobs");
  const next = PAGES.slice(here + 1).find(([p]) => (PAGE_KINDS[p] || []).length);
  return next ? PAGE_KINDS[next[0]][0] : (kinds[0] || {}).name;
}

async function start() {
  try {
    kinds = (await api("/jobs/kinds")).data;
  } catch (e) {
    say($("#submit-msg"), e.message, "error");
    ready();
    return;
  }
  // the title only (the select stays narrow enough for the side panel); the code name is in
  // the help line below it
  fillSelect($("#kind"), kinds.map((k) => [k.name, k.title]));
  fillSelect($("#kind-filter"), [["", "all kinds"], ...kinds.map((k) => [k.name, k.name])], filter.kind);
  showKind(q.new || firstKind());
  await refresh(true);
  ready();
  setInterval(() => refresh(), 2000);
  setInterval(() => {
    for (const r of rows.values()) {
      if (r.job.state === "running") r.tr.querySelector(".dur").textContent = duration(r.job);
    }
  }, 1000);
}

start();
