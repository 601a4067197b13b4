// Compare: GET /figures/compare?jobs=..&calibrations=.. for the results ticked (in the URL).

import { figureSource, list } from "../api.js";
import { Board } from "../board.js";
import { $, $$, h, say } from "../dom.js";
import { busy, frame, ready } from "../frame.js";
import { jobLabel } from "../jobs.js";
import { csvList, params, setParams } from "../url.js";
import { rig3dPanel } from "../rig3d.js";
import { KINDS } from "../site.js";

frame("compare");
const slot = $("#rig3d");
const rig3d = rig3dPanel(slot);
slot.hidden = true; // shown while a job that replays as one run is ticked
let runJobs = new Set(); // the jobs the 3D rig replays as one run (rig runs)

const TMAX = "% of T_max";
/** The metrics' code names (server/figures: the rig run's, the calibration's and the
 * campaign's metrics) as labels with units. */
const METRICS = {
  // a rig run (sim.rig's metrics, server/figures/run.py)
  revs: ["logged revolutions", "rev"],
  f_hz_mean: ["mean speed", "Hz"],
  omega_mean: ["mean speed", "rad/s"],
  pulsating_pct: ["pulsating torque, measured", TMAX],
  pulsating_pct_true: ["pulsating torque, true", TMAX],
  rms_current: ["RMS current", "A"],
  tracking_error_pct: ["tracking error", "% of peak"],
  duty_max: ["largest duty (PWM period)", ""],
  duty_max_state: ["largest duty (state average)", ""],
  n_saturated: ["phase-samples at the duty limit", ""],
  brake_strength: ["brake strength", ""],
  n_samples: ["control samples simulated", ""],
  seed: ["seed", ""],
  tau_ref: ["torque set-point", "Nm"],
  f_hz_set: ["set speed", "Hz"],
  // a calibration (server/figures/calibration.py)
  epsilon: ["system gain ε (eq. 5.24)", ""],
  cogging_rms: ["cogging estimate RMS", "Nm"],
  cogging_peak: ["cogging estimate peak", "Nm"],
  residual_rms: ["residual after the cogging estimate, RMS", "Nm"],
  rest_rms: ["'rest' outside the cogging orders, RMS", "Nm"],
  cogging_spread_pct: ["cogging spread between set-points", "% of peak"],
  rank: ["rank of the design matrix", ""],
  condition: ["condition number", ""],
  gain_epsilon: ["H1: system gain ε", ""],
  gain_orders_kept: ["H1: mechanical orders that gave ε", ""],
  gain_magnitude_spread: ["H1: spread (std) of |H1| over those orders", "Nm/Nm"],
  gain_max_abs_phase_deg: ["H1: largest |phase| over those orders", "deg"],
  gain_min_coherence: ["H1: smallest coherence over those orders (eq. 5.30)", ""],
  gain_n_segments: ["H1: segments averaged", ""],
  P: ["pole pairs", ""],
  n_enc: ["encoder states", ""],
  // a campaign (sim.campaign's bands and stats)
  wall_s: ["computing time", "s"],
  sin_pct: ["SIN uncalibrated, mean pulsating torque", TMAX],
  uncalibrated_prcw_pct: ["PRCW methods uncalibrated, mean pulsating torque", TMAX],
  calibrated_prcw_pct: ["PRCW methods calibrated, mean pulsating torque", TMAX],
  tdm_lowest_or_tied: ["TDM lowest or tied after calibration", "yes/no"],
  controller_error_pct: ["controller error (TDM, calibrated, fig. 8.1)", TMAX],
};
const STATS = {
  mean: ["mean pulsating torque, measured", TMAX],
  true_mean: ["mean pulsating torque, true", TMAX],
  std: ["spread (std) of the pulsating torque", TMAX],
  min: ["smallest pulsating torque", TMAX],
  max: ["largest pulsating torque", TMAX],
  current_increase: ["current increase over SIN", "%"],
};

/** A metric's code name as [label, unit]. */
function metricLabel(key) {
  if (METRICS[key]) return METRICS[key];
  let m = key.match(/^(alpha|beta)_([abc])$/);
  if (m) return [`${m[1] === "alpha" ? "α" : "β"}, phase ${m[2]} (eq. 5.${m[1] === "alpha" ? 1 : 2})`, m[1] === "beta" ? "A" : ""];
  m = key.match(/^(.+)_(uncalibrated|calibrated)_(true_mean|mean|std|min|max|current_increase)_pct$/);
  if (m) return [`${m[1]} ${m[2]}: ${STATS[m[3]][0]}`, STATS[m[3]][1]];
  const unit = /_pct$/.test(key) ? "%" : /_hz$/.test(key) ? "Hz" : /_s$/.test(key) ? "s" : /_deg$/.test(key) ? "deg" : "";
  return [key.replace(/_(pct|hz|s|deg)$/, "").replace(/_/g, " "), unit];
}

/** The metrics table with labels and units in place of the code names (kept in the rows'
 * titles); a yes/no metric as yes/no. */
function labelMetrics(set) {
  for (const t of set.tables || []) {
    if (t.key !== "metrics") continue;
    t.wide = true; // the labels read on one line
    t.rowTitles = t.rows.map((r) => String(r[0]));
    t.rows = t.rows.map(([key, ...vals]) => {
      const [label, unit] = metricLabel(String(key));
      const yesNo = unit === "yes/no";
      const cells = yesNo ? vals.map((v) => (v === null || v === undefined ? v : Boolean(v))) : vals;
      const text = label[0].toUpperCase() + label.slice(1);
      return [unit && !yesNo ? `${text} (${unit})` : text, ...cells];
    });
  }
  return set;
}

const board = new Board($("#board"));
const msg = $("#msg");
/** The kinds whose results compare (the registry's `compare`). */
const COMPARED = Object.keys(KINDS).filter((k) => KINDS[k].compare);

function boxes(root, items, chosen, name) {
  root.replaceChildren(...items.map(([id, label]) => {
    const cb = h("input", { type: "checkbox", id: `${name}-${id}`, value: id, name });
    cb.checked = chosen.has(String(id));
    return h("label", { class: "check", for: cb.id }, cb, label);
  }));
  if (!items.length) root.append(h("p", { class: "muted small" }, `No ${name} yet.`));
}

const ticked = (name) => $$(`input[name=${name}]:checked`).map((b) => b.value);

async function draw() {
  const jobs = ticked("jobs");
  const cals = ticked("calibrations");
  let shown = null;
  if (jobs.length + cals.length >= 2) {
    // the figures are asked for first; the URL and the 3D view follow while they come
    const qs = new URLSearchParams();
    if (jobs.length) qs.set("jobs", jobs.join(","));
    if (cals.length) qs.set("calibrations", cals.join(","));
    const figures = figureSource(`/figures/compare?${qs}`);
    shown = board.show(async (query, opts) => labelMetrics(await figures(query, opts)));
    shown.catch(() => {}); // awaited below
  }
  setParams({ jobs, calibrations: cals });
  // The first two runs ticked replay side by side in the 3D view.
  const runs = jobs.filter((id) => runJobs.has(id));
  slot.hidden = !runs.length; // no empty 3D panel beside calibrations or campaigns
  if (runs.length) rig3d.show(runs[0], runs[1]);
  if (!shown) {
    say(msg, "Tick two or more results to compare.", "info");
    board.clear("Tick two or more results to compare them.");
    return;
  }
  try {
    say(msg, "");
    await busy(shown);
  } catch (e) {
    say(msg, e.message, "error");
  }
}

(async () => {
  const q = params();
  try {
    const [byKind, cals] = await Promise.all([
      Promise.all(COMPARED.map((k) => list(`/jobs?kind=${k}&state=succeeded`))),
      list("/calibrations"),
    ]);
    const jobs = byKind.flat().sort((a, b) => b.id - a.id);
    runJobs = new Set(jobs.filter((j) => KINDS[j.kind].replay === "run").map((j) => String(j.id)));
    boxes($("#jobs-list"), jobs.map((j) => [j.id, jobLabel(j, false)]), new Set(csvList(q.jobs)), "jobs");
    boxes($("#cals-list"), cals.sort((a, b) => b.id - a.id).map((c) => [c.id, `#${c.id} ${c.name} (${c.source})`]),
      new Set(csvList(q.calibrations)), "calibrations");
  } catch (e) {
    say(msg, e.message, "error");
    ready();
    return;
  }
  $("#pick").addEventListener("change", draw);
  await draw();
  ready();
})();
