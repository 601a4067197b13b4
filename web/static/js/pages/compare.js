// Compare: GET /figures/compare?jobs=..&calibrations=.. for the results ticked (in the URL).

import { $, $$, Board, api, busy, csvList, frame, h, jobLabel, list, params, ready, say, setParams } from "../common.js";
import { rig3dPanel } from "../rig3d.js";

frame("compare");
const rig3d = rig3dPanel($("#rig3d"));
let rigJobs = new Set();

const board = new Board($("#board"));
const msg = $("#msg");
const KINDS = ["rig", "campaign", "calibration"];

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
  setParams({ jobs, calibrations: cals });
  // The first two rig runs ticked replay side by side in the 3D view.
  const runs = jobs.filter((id) => rigJobs.has(id));
  rig3d.show(runs[0], runs[1]);
  if (jobs.length + cals.length < 2) {
    say(msg, "Tick two or more results to compare.", "info");
    board.clear("Tick two or more results to compare them.");
    return;
  }
  const qs = new URLSearchParams();
  if (jobs.length) qs.set("jobs", jobs.join(","));
  if (cals.length) qs.set("calibrations", cals.join(","));
  try {
    const set = await busy(api(`/figures/compare?${qs}`));
    say(msg, "");
    await board.render(set);
  } catch (e) {
    say(msg, e.message, "error");
  }
}

(async () => {
  const q = params();
  try {
    const [byKind, cals] = await Promise.all([
      Promise.all(KINDS.map((k) => list(`/jobs?kind=${k}&state=succeeded`))),
      list("/calibrations"),
    ]);
    const jobs = byKind.flat().sort((a, b) => b.id - a.id);
    rigJobs = new Set(jobs.filter((j) => j.kind === "rig").map((j) => String(j.id)));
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
