// Jobs: following a job over its server-sent events, its progress bar, its duration, and a
// job or a job kind named in words (the kinds' titles come from the server's registry).

import { API, api } from "./api.js";
import { h } from "./dom.js";
import { KINDS } from "./site.js";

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

/** A job kind in words, from its title in the registry: "rig run", "chapter 7 campaign"
 * (an acronym such as PTD keeps its capitals). */
export function kindName(kind) {
  const title = (KINDS[kind] || {}).title || `${kind} job`;
  return /^[A-Z][a-z]/.test(title) ? title[0].toLowerCase() + title.slice(1) : title;
}

/** A job kind with its article: "a rig run", "an ...". */
export function kindWords(kind) {
  const name = kindName(kind);
  return `${/^[aeiou]/i.test(name) ? "an" : "a"} ${name}`;
}
