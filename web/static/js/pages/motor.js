// Motor: the back EMF and cogging of a preset, a stored motor or a harmonic description
// (figs 7.3, 7.10, 7.12, 7.13, 7.16), and the forms that create motors.

import { api, figureSource, list } from "../api.js";
import { Board } from "../board.js";
import { $, $$, fillSelect, h, say } from "../dom.js";
import { busy, frame, ready } from "../frame.js";
import { simpleTable } from "../tables.js";
import { params, setParams } from "../url.js";

frame("motor");

const board = new Board($("#board"));
const q = params();
let stored = [];
let presets = [];

// ---------------------------------------------------------------- showing a motor

async function show(choice, spec) {
  const msg = $("#msg");
  let source;
  let info;
  if (spec) {
    source = figureSource("/figures/motor", { method: "POST", body: { motor: spec } });
    info = `Preview of "${spec.name || "motor"}" (not stored).`;
  } else if (/^\d+$/.test(choice)) {
    source = figureSource(`/figures/motors/${choice}`);
    const m = stored.find((x) => String(x.id) === choice);
    info = m
      ? `#${m.id} ${m.name}: ${m.pole_pairs} pole pairs, ${m.encoder_states} encoder states, from ${m.source}.`
      : "";
  } else {
    source = figureSource("/figures/motor", { method: "POST", body: { motor: { preset: choice } } });
    info = `The built-in ${choice} motor (preset).`;
  }
  try {
    await busy(board.show(source));
    setParams(spec ? { spec: JSON.stringify(spec) } : { motor: choice });
    $("#motor-info").textContent = info;
    $("#to-explorer").href = spec ? "/explorer" : `/explorer?motor=${encodeURIComponent(choice)}`;
    say(msg, "");
  } catch (e) {
    say(msg, e.message, "error");
  }
}

function storedTable() {
  const rows = stored.map((m) => [
    `#${m.id}`, m.name, m.pole_pairs, m.encoder_states, m.source,
    h("button", { type: "button", class: "secondary small", onclick: () => pick(String(m.id)), "aria-label": `Show motor ${m.id}` }, "Show"),
  ]);
  $("#motors").replaceChildren(rows.length
    ? simpleTable(["id", "name", "pole pairs", "encoder states", "source", ""], rows)
    : h("p", { class: "muted" }, "No stored motor yet: create one with the forms."));
}

async function loadChoices(selected) {
  [presets, stored] = await Promise.all([api("/motors/presets").then((r) => r.data), list("/motors")]);
  fillSelect($("#motor"), [
    ...presets.map((p) => [p, `${p} (preset)`]),
    ...stored.map((m) => [String(m.id), `#${m.id} ${m.name}`]),
  ], selected);
  fillSelect($("#p-preset"), presets.map((p) => [p, p]));
  storedTable();
}

function pick(choice) {
  $("#motor").value = choice;
  show(choice);
}

$("#motor").addEventListener("change", (ev) => show(ev.target.value));

// ---------------------------------------------------------------- forms

function formMsg(form) {
  return form.querySelector(".msg");
}

async function created(form, motor) {
  say(formMsg(form), `Motor #${motor.id} "${motor.name}" created.`, "ok");
  await loadChoices(String(motor.id));
  show(String(motor.id));
}

$("#form-preset").addEventListener("submit", async (ev) => {
  ev.preventDefault();
  const f = ev.currentTarget;
  const body = { preset: $("#p-preset").value };
  if ($("#p-name").value.trim()) body.name = $("#p-name").value.trim();
  if ($("#p-states").value) body.encoder_states = Number($("#p-states").value);
  try {
    await created(f, await api("/motors", { method: "POST", body }));
  } catch (e) {
    say(formMsg(f), e.message, "error");
  }
});

function harmonicLines(text, what) {
  return text.split("\n").map((l) => l.trim()).filter(Boolean).map((l, k) => {
    const v = l.split(/[\s,;]+/).map(Number);
    if (v.length < 2 || v.some((x) => !Number.isFinite(x))) {
      throw new Error(`${what}, line ${k + 1}: expected "order amplitude [phase]"`);
    }
    return { order: Math.round(v[0]), amplitude: v[1], phase_deg: v[2] || 0 };
  });
}

function triple(text, what) {
  if (!text.trim()) return undefined;
  const v = text.split(/[\s,;]+/).filter(Boolean).map(Number);
  if (v.length !== 3 || v.some((x) => !Number.isFinite(x))) throw new Error(`${what}: three numbers, for phases a, b, c`);
  return v;
}

function harmonicSpec() {
  const kind = $("#h-kind").value;
  let emf;
  if (kind === "sinusoidal") emf = { sinusoidal: { k_peak: Number($("#h-kpeak").value) } };
  else if (kind === "trapezoidal") {
    emf = { trapezoidal: { k_peak: Number($("#h-kpeak").value), rise_deg: Number($("#h-rise").value), n_max: Number($("#h-nmax").value) } };
  } else emf = { harmonics: harmonicLines($("#h-emf").value, "back-EMF harmonics") };
  const scale = triple($("#h-scale").value, "phase scale");
  const shift = triple($("#h-shift").value, "phase shift");
  if (scale) emf.scale = scale;
  if (shift) emf.shift_deg = shift;
  const spec = {
    name: $("#h-name").value.trim() || "motor",
    pole_pairs: Number($("#h-pp").value),
    encoder_states: Number($("#h-states").value),
    back_emf: emf,
  };
  const cog = harmonicLines($("#h-cog").value, "cogging harmonics");
  if (cog.length) spec.cogging = { harmonics: cog, orders: $("#h-cog-orders").value };
  return spec;
}

function syncEmfKind() {
  const kind = $("#h-kind").value;
  for (const e of $$("[data-emf]", $("#form-harmonics"))) e.hidden = !e.dataset.emf.split(" ").includes(kind);
}
$("#h-kind").addEventListener("change", syncEmfKind);
syncEmfKind();

$("#form-harmonics").addEventListener("submit", async (ev) => {
  ev.preventDefault();
  const f = ev.currentTarget;
  try {
    await created(f, await api("/motors", { method: "POST", body: harmonicSpec() }));
  } catch (e) {
    say(formMsg(f), e.message, "error");
  }
});

$("#h-preview").addEventListener("click", async () => {
  const f = $("#form-harmonics");
  try {
    const spec = harmonicSpec();
    say(formMsg(f), "");
    await show(null, spec);
  } catch (e) {
    say(formMsg(f), e.message, "error");
  }
});

$("#form-upload").addEventListener("submit", async (ev) => {
  ev.preventDefault();
  const f = ev.currentTarget;
  if (!$("#u-emf").files.length) {
    say(formMsg(f), "Choose the back-EMF CSV file.", "error");
    return;
  }
  const data = new FormData();
  data.append("emf", $("#u-emf").files[0]);
  if ($("#u-cog").files.length) data.append("cogging", $("#u-cog").files[0]);
  data.append("pole_pairs", $("#u-pp").value);
  data.append("name", $("#u-name").value || "uploaded");
  if ($("#u-states").value) data.append("encoder_states", $("#u-states").value);
  try {
    await created(f, await api("/motors/upload", { method: "POST", form: data }));
  } catch (e) {
    say(formMsg(f), e.message, "error");
  }
});

// ---------------------------------------------------------------- start

async function start() {
  try {
    await loadChoices(q.motor);
  } catch (e) {
    say($("#msg"), e.message, "error");
    ready();
    return;
  }
  if (q.spec) {
    try {
      await show(null, JSON.parse(q.spec));
      ready();
      return;
    } catch {
      /* fall through to the selected motor */
    }
  }
  await show($("#motor").value);
  ready();
}

start();
