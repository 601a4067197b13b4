// Calibration: a stored calibration's alpha, beta, epsilon and figures (figs 7.17-7.22 as far
// as stored), its exports, and the upload of rig logs that runs a calibration job.

import { api, figureSource, list } from "../api.js";
import { Board } from "../board.js";
import { $, fillSelect, fmt, h, say } from "../dom.js";
import { busy, frame, ready } from "../frame.js";
import { follow, progressBar, updateBar } from "../jobs.js";
import { RESULT_PAGE } from "../site.js";
import { simpleTable } from "../tables.js";
import { csvList, params, setParams } from "../url.js";

const PAGE = "calibration";
frame(PAGE);

const board = new Board($("#board"));
const select = $("#calibration");
const msg = $("#msg");
let cals = [];
let formats = ["calibration"];

async function exportFormats() {
  try {
    const doc = await fetch("/openapi.json").then((r) => r.json());
    const op = doc.paths["/api/v1/calibrations/{calibration_id}/export/{fmt}"].get;
    let schema = op.parameters.find((p) => p.name === "fmt").schema;
    if (schema.$ref) schema = doc.components.schemas[schema.$ref.split("/").pop()];
    if (Array.isArray(schema.enum)) return schema.enum;
  } catch {
    /* the file format alone */
  }
  return ["calibration"];
}

/** A link to the job that made a calibration: the page of its results when that is another
 * page (a campaign's), else the Jobs list of its kind. */
function jobLink(id) {
  const a = h("a", { href: "/jobs" }, `job #${id}`);
  api(`/jobs/${id}`).then((job) => {
    const page = RESULT_PAGE[job.kind];
    a.href = page && page !== PAGE && job.state === "succeeded" ? `/${page}?job=${id}` : `/jobs?kind=${job.kind}`;
  }).catch(() => {});
  return a;
}

function info(c) {
  // A dynamic sensor's α and β are referred to it (eqs 5.1-5.2); the calibration file and
  // the exports carry them divided by ε (eq. 5.24): both are shown.
  const eps = c.epsilon;
  const sensor = (c.metrics && c.metrics.sensor) || "dynamic";
  const trueUnits = eps != null && eps > 0 && sensor === "dynamic";
  const rows = ["a", "b", "c"].map((p, k) => {
    const row = [`phase ${p}`, c.alpha[k], c.beta[k]];
    return trueUnits ? row.concat([c.alpha[k] / eps, c.beta[k] / eps]) : row;
  });
  const head = trueUnits
    ? ["", "α, sensor (eq. 5.1)", "β (A), sensor (eq. 5.2)", "α / ε (file, exports)", "β / ε (A, file, exports)"]
    : ["", "α (eq. 5.1)", "β (A, eq. 5.2)"];
  const parts = [
    h("p", { class: "small" }, `#${c.id} ${c.name}, from ${c.source}`,
      c.job_id ? [" (", jobLink(c.job_id), ")"] : null),
    simpleTable(head, rows),
    h("p", { class: "small", style: "margin-top:.4rem" }, `ε (eq. 5.24): ${fmt(c.epsilon)}`,
      trueUnits ? ". The calibration file and every export hand α, β and the cogging on in true units, divided by ε." : null),
  ];
  $("#cal-info").replaceChildren(...parts);
  exportLinks(c);
}

/** The calibration's download links, one a format known (`formats`). */
function exportLinks(c) {
  $("#exports").replaceChildren(...formats.map((f) => h("a", {
    class: "button secondary small", href: `/api/v1/calibrations/${c.id}/export/${f}`, download: "",
    "data-format": f,
  }, f)));
}

/** Show calibration `id`. `listed`: a promise of whether the list (still being read) holds
 * it (its figures are asked for meanwhile and drawn only if it does). False when it was not
 * shown (not listed). The export links name the formats known by then (all of them once
 * `exportFormats` has answered: `loadForms`). */
async function show(id, listed = null) {
  if (!id) {
    $("#cal-info").replaceChildren(h("p", { class: "muted" }, "No calibration yet: run a campaign or calibrate uploaded logs."));
    $("#exports").replaceChildren();
    board.clear("No calibration to draw.");
    return true;
  }
  // the figures asked for at once, beside the list that says whether to draw them
  const shown = board.show(figureSource(`/figures/calibrations/${id}`), { until: listed, tablesFirst: false });
  shown.catch(() => {}); // awaited below
  if (listed && !(await listed)) return false;
  setParams({ calibration: id });
  const c = cals.find((x) => String(x.id) === String(id));
  if (c) info(c);
  try {
    say(msg, "");
    await busy(shown);
  } catch (e) {
    say(msg, e.message, "error");
    board.clear();
  }
  return true;
}

async function loadList(selected) {
  cals = (await list("/calibrations")).sort((a, b) => b.id - a.id);
  fillSelect(select, cals.map((c) => [String(c.id), `#${c.id} ${c.name} (${c.source})`]), selected);
  select.disabled = !cals.length;
}

select.addEventListener("change", () => show(select.value));

// ---------------------------------------------------------------- upload

$("#upload").addEventListener("submit", async (ev) => {
  ev.preventDefault();
  const out = $("#upload-msg");
  const log = $("#u-log").files[0];
  if (!log) {
    say(out, "Choose the rig log CSV.", "error");
    return;
  }
  const data = new FormData();
  data.append("log", log);
  if ($("#u-emf").files[0]) data.append("emf", $("#u-emf").files[0]);
  if ($("#u-motor").value) data.append("motor_id", $("#u-motor").value);
  if ($("#u-name").value) data.append("name", $("#u-name").value); // else the server's default
  for (const [id, key] of [["#u-pp", "pole_pairs"], ["#u-states", "encoder_states"], ["#u-eps", "epsilon"]]) {
    if ($(id).value) data.append(key, $(id).value);
  }
  data.append("sensor", $("#u-sensor").value);
  data.append("model", $("#u-model").value);
  data.append("method", $("#u-method").value);
  data.append("star", $("#u-star").checked ? "true" : "false");
  for (const t of csvList($("#u-tau").value)) data.append("tau_ref", t);
  $("#u-submit").disabled = true;
  say(out, "Uploading…", "info");
  try {
    const job = await api("/calibrations", { method: "POST", form: data });
    say(out, `Calibration job #${job.id} queued.`, "info");
    const bar = progressBar(job);
    $("#upload-progress").hidden = false;
    $("#upload-progress").replaceChildren(bar);
    const done = await follow(job.id, (j) => {
      updateBar(bar, j);
      if (j.state === "running") say(out, `Job #${j.id}: ${j.message || "running"}`, "info");
    });
    if (done && done.state === "succeeded") {
      await loadList();
      const c = cals.find((x) => x.job_id === job.id);
      say(out, c ? `Calibration #${c.id} created by job #${job.id}.` : `Job #${job.id} succeeded.`, "ok");
      if (c) {
        select.value = String(c.id);
        show(c.id);
      }
    } else {
      say(out, `Job #${job.id} ${done ? done.state : "ended"}: ${(done && done.error) || ""}`, "error");
    }
  } catch (e) {
    say(out, e.message, "error");
  } finally {
    $("#u-submit").disabled = false;
  }
});

// ---------------------------------------------------------------- start

/** The export formats (the export links) and the stored motors (the upload form), asked
 * for once the first chart is drawn: neither stands before it. */
async function loadForms(listed) {
  const [fmts, motors] = await Promise.all([exportFormats(), list("/motors"), listed]);
  formats = fmts;
  fillSelect($("#u-motor"), [["", "(none: the uploaded back EMF)"],
    ...motors.map((m) => [String(m.id), `#${m.id} ${m.name} · ${m.encoder_states} states`])]);
  const c = cals.find((x) => String(x.id) === String(params().calibration || select.value));
  if (c && $("#exports").children.length) exportLinks(c); // in every format
}

(async () => {
  const q = params();
  // a calibration named in the URL: its figures are the page's first request, drawn once
  // the list (asked for next) holds it
  let inList = null;
  const listedGate = q.calibration ? new Promise((resolve) => { inList = resolve; }) : null;
  const early = q.calibration ? show(q.calibration, listedGate) : null;
  const listed = loadList(q.calibration);
  if (inList) {
    listed.then(() => inList(cals.some((x) => String(x.id) === String(q.calibration))), () => inList(false));
  }
  const loaded = Promise.resolve(early).catch(() => {}).then(() => loadForms(listed));
  try {
    await listed;
  } catch (e) {
    say(msg, e.message, "error");
    ready();
    return;
  }
  if (early && (await early)) {
    await loaded.catch((e) => say(msg, e.message, "error"));
    ready();
    return;
  }
  let missing = "";
  if (q.calibration && !cals.some((x) => String(x.id) === String(q.calibration))) {
    missing = `There is no calibration #${q.calibration}`;
  }
  if (q.job && !q.calibration) {
    const c = cals.find((x) => String(x.job_id) === q.job);
    if (c) select.value = String(c.id);
    else missing = `Job #${q.job} made no calibration`;
  }
  await show(select.value);
  if (missing) {
    say(msg, select.value ? `${missing}; showing #${select.value}.` : `${missing}.`, "error");
  }
  try {
    await loaded;
  } catch (e) {
    say(msg, e.message, "error");
  }
  ready();
})();
