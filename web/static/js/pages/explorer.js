// Method explorer: POST /figures/waveform on every input change (debounced while typing;
// a request still in flight is aborted): the per-phase current and the torque output in one
// chart of two panels (figs 4.1, 4.2, 4.6), drawn by one Plotly.react, and the metrics table.

import { api, figureSource, list, motorBody } from "../api.js";
import { Board } from "../board.js";
import { whenPlotly } from "../charts.js";
import { $, debounce, fillSelect, h, say } from "../dom.js";
import { busy, frame, ready } from "../frame.js";
import { csvList, params, setParamsAfterPaint } from "../url.js";

frame("explorer");

const OVERLAYS = ["SIN", "MCM", "FDM", "TDM", "PLM", "FDM*", "TDM*"];
const board = new Board($("#board"));
const q = params();
const el = {
  motor: $("#motor"), method: $("#method"), tau: $("#tau"), tauRange: $("#tau-range"),
  star: $("#star"), cogging: $("#cogging"), fullScale: $("#full-scale"), L: $("#L"), N: $("#N"),
  estimate: $("#estimate"), msg: $("#msg"),
};

for (const name of OVERLAYS) {
  const id = `ov-${name.replace("*", "star").toLowerCase()}`;
  const cb = h("input", { type: "checkbox", id, value: name });
  $("#overlay").append(h("label", { class: "check", for: id }, cb, name));
}
const overlayBoxes = () => Array.from(document.querySelectorAll("#overlay input"));

function state() {
  const fdm = el.method.value === "fdm";
  return {
    motor: el.motor.value,
    method: el.method.value,
    tau: el.tau.value,
    star: el.star.checked ? "1" : "",
    cog: el.cogging.checked ? "" : "0",
    fs: el.fullScale.value === "reference" ? "" : el.fullScale.value,
    L: fdm ? el.L.value : "",
    N: fdm ? el.N.value : "",
    estimate: el.estimate.value,
    overlay: overlayBoxes().filter((b) => b.checked).map((b) => b.value),
  };
}

function body(s) {
  const b = {
    ...motorBody(s.motor),
    method: s.method,
    tau_ref: Number(s.tau),
    star: s.star === "1",
    cogging: s.cog !== "0",
    full_scale: s.fs || "reference",
  };
  if (s.L) b.L = Number(s.L);
  if (s.N) b.N = Number(s.N);
  if (s.estimate) b.estimate_id = Number(s.estimate);
  if (s.overlay.length) b.overlay = s.overlay;
  return b;
}

function syncControls() {
  const fdm = el.method.value === "fdm";
  el.L.disabled = !fdm;
  el.N.disabled = !fdm;
  $("#fdm-options").classList.toggle("muted", !fdm);
}

// the newest input wins: a request still in flight when the inputs change is aborted
let inflight = null;
// the first view's figures, asked for before the motor lists are in (its motor is the
// URL's): {key, answer}, taken by the first draw that asks for the same
let early = null;

function waveformSource(b) {
  const source = figureSource("/figures/waveform", { method: "POST", body: b });
  const key = JSON.stringify(b);
  return (query, opts) => {
    if (early && early.key === key && early.width === query.width && query.first === null) {
      const { answer } = early;
      early = null;
      return answer;
    }
    return source(query, opts);
  };
}

async function draw() {
  const s = state();
  if (s.tau === "" || !Number.isFinite(Number(s.tau))) {
    say(el.msg, "Enter a torque set-point in Nm.", "error");
    el.tau.setAttribute("aria-invalid", "true");
    return;
  }
  // the input's own limits (min, max): a value outside is refused with its validity message,
  // not drawn (the step is only the spinner's: 2.05 Nm is a set-point too)
  const v = el.tau.validity;
  if (v.rangeOverflow || v.rangeUnderflow || v.badInput) {
    const why = el.tau.validationMessage || `Value must be between ${el.tau.min} and ${el.tau.max}.`;
    const shown = board.cards.size ? " The charts still show the last valid set-point." : "";
    say(el.msg, `Torque set-point ${el.tau.value} Nm refused: ${why}${shown}`, "error");
    if (!shown) board.clear(`Enter a torque set-point from ${el.tau.min} to ${el.tau.max} Nm to draw the charts.`);
    el.tau.setAttribute("aria-invalid", "true");
    return;
  }
  el.tau.removeAttribute("aria-invalid");
  if (inflight) inflight.abort();
  const mine = new AbortController();
  inflight = mine;
  // the chart in full (it is in view): its traces cut to its width
  const source = waveformSource(body(s));
  try {
    await busy(board.show(source, { first: null, tablesFirst: false, tag: JSON.stringify(s), opts: { signal: mine.signal } }));
    if (mine.signal.aborted) return;
    say(el.msg, "");
    document.body.dataset.view = JSON.stringify(s); // the inputs the charts show
  } catch (e) {
    if (e.name !== "AbortError") say(el.msg, e.message, "error");
  } finally {
    // the URL follows the inputs once their charts are drawn (or refused) and on screen:
    // a history update while the request is on its way delays its answer
    if (!mine.signal.aborted) setParamsAfterPaint(s);
    if (inflight === mine) inflight = null;
  }
}

const typed = debounce(draw, 250);

function changed(ev) {
  if (ev.target === el.method) syncControls();
  if (ev.target === el.tauRange) el.tau.value = el.tauRange.value;
  if (ev.target === el.tau && el.tau.value !== "") el.tauRange.value = el.tau.value;
  // discrete controls redraw at once; typing waits for a pause
  if (ev.type === "input" && ev.target.matches("input[type=number], input[type=range]")) typed();
  else if (ev.type === "change") typed.flush();
}

/** The inputs from the URL (the motor and estimate lists are filled later). */
function fromUrl() {
  if (q.method) el.method.value = q.method;
  if (q.tau) el.tau.value = q.tau;
  el.tauRange.value = el.tau.value;
  el.star.checked = q.star === "1";
  el.cogging.checked = q.cog !== "0";
  if (q.fs) el.fullScale.value = q.fs;
  if (q.L) el.L.value = q.L;
  if (q.N) el.N.value = q.N;
  const ov = new Set(csvList(q.overlay));
  overlayBoxes().forEach((b) => { b.checked = ov.has(b.value); });
  syncControls();
}

async function start() {
  fromUrl();
  const presetsAsked = api("/motors/presets");
  const lists = Promise.all([presetsAsked, list("/motors")]);
  let asked = null;
  if (q.motor && !/^\d+$/.test(q.motor) && !q.estimate && el.tau.value !== "" && el.tau.checkValidity()) {
    // the URL names a preset motor: its figures are asked for beside the motor lists, and
    // plotly.js compiles meanwhile; the first draw takes them if the lists hold the motor
    // (a name that is no preset draws the first preset, asked for then)
    const b = body({ ...state(), motor: q.motor, estimate: "" });
    const width = board.chartWidth();
    const answer = figureSource("/figures/waveform", { method: "POST", body: b })({ width, first: null });
    answer.catch(() => {}); // its error is said by the draw that takes it
    whenPlotly().catch(() => {});
    asked = Promise.resolve({ key: JSON.stringify(b), width, answer });
  }
  try {
    const [presets, stored] = await lists;
    fillSelect(el.motor, [
      ...presets.data.map((p) => [p, `${p} (preset)`]),
      ...stored.map((m) => [String(m.id), `#${m.id} ${m.name}`]),
    ], q.motor || presets.data[0]);
    fillSelect(el.estimate, [
      ["", "the motor itself (no mismatch)"],
      ...stored.map((m) => [String(m.id), `#${m.id} ${m.name} · ${m.pole_pairs} pp · ${m.encoder_states} states`]),
    ], q.estimate || "");
  } catch (e) {
    say(el.msg, e.message, "error");
    ready();
    return;
  }
  early = asked ? await asked : null;
  if (early && early.key !== JSON.stringify(body(state()))) early = null;
  const form = $("#controls");
  form.addEventListener("input", changed);
  form.addEventListener("change", changed);
  form.addEventListener("submit", (ev) => {
    ev.preventDefault();
    typed.flush();
  });
  await draw();
  ready();
}

start();
