// Campaign: the figures of a succeeded job of the page's kinds (a campaign, a tolerance
// study: GET /figures/jobs/{id}), and for a kind the 3D rig replays the replay of the runs
// it keeps (its summary's `replay.runs`: the last revolution of every run at one
// speed; the viewer's key of run K of job J is "J-K").

import { api } from "../api.js";
import { $, fillSelect, h } from "../dom.js";
import { params, setParams } from "../url.js";
import { jobPage } from "../jobview.js";
import { rig3dPanel } from "../rig3d.js";
import { KINDS } from "../site.js";

const initial = params(); // read before the job picker rewrites the URL
const slot = $("#rig3d");
const pick = h("div", { class: "panel replay-pick", hidden: true });
slot.before(pick);
const rig3d = rig3dPanel(slot);

const label = (r) => `${r.stage} ${r.configuration} ${r.tau_ref} Nm ${r.f_hz} Hz`;

/** The default pair: uncalibrated SIN beside calibrated TDM at the largest set-point kept. */
function defaults(runs) {
  const top = Math.max(...runs.map((r) => r.tau_ref));
  const find = (stage, cfg) =>
    runs.findIndex((r) => r.stage === stage && r.configuration === cfg && r.tau_ref === top);
  const a = find("uncalibrated", "SIN");
  const b = find("calibrated", "TDM");
  return [a >= 0 ? a : 0, b >= 0 ? b : -1];
}

async function showReplay(id, job) {
  let runs = [];
  if (KINDS[job.kind].replay) {
    try {
      const res = await api(`/results/${id}`);
      runs = ((res.summary || {}).replay || {}).runs || [];
    } catch {
      runs = [];
    }
  }
  if (!runs.length) {
    pick.hidden = true;
    slot.hidden = true;
    return;
  }
  slot.hidden = false;
  pick.hidden = false;
  const options = runs.map((r, k) => [`${id}-${k}`, label(r)]);
  const [a, b] = defaults(runs);
  const url = String(initial.job) === String(id) ? initial : {};
  const want = (key, k) => (url[key] && options.some(([v]) => v === url[key]) ? url[key] : k);
  const run = h("select", { id: "replay-run", name: "replay-run" });
  const side = h("select", { id: "replay-compare", name: "replay-compare" });
  fillSelect(run, options, want("replay", options[a][0]));
  fillSelect(side, [["", "(none)"], ...options], want("beside", b >= 0 ? options[b][0] : ""));
  const update = () => {
    setParams({ job: id, replay: run.value, beside: side.value || null });
    rig3d.show(run.value, side.value || null);
  };
  run.addEventListener("change", update);
  side.addEventListener("change", update);
  pick.replaceChildren(
    h("h2", {}, "Replay a run of this campaign in 3D"),
    h("p", { class: "muted small" },
      `${runs.length} runs kept (the last revolution of each at ${runs[0].f_hz} Hz).`),
    h("div", { class: "field" }, h("label", { for: "replay-run" }, "Run"), run),
    h("div", { class: "field" }, h("label", { for: "replay-compare" }, "Side by side"), side),
  );
  rig3d.show(run.value, side.value || null);
}

jobPage({
  page: "campaign",
  // the speed x torque maps (each with its 3D surface behind the card's button), the
  // harmonic comparisons and the currents of fig. 7.26 each share a card with a chooser
  groups: {
    surface_: "Speed × torque map: stage and configuration",
    harmonics_: "Configuration",
    currents_: "Set-point",
  },
  onShow: (id, job) => showReplay(id, job),
});
