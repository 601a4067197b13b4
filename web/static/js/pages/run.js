// Run: the figures of a succeeded rig run (GET /figures/jobs/{id}), replayed in the 3D view.

import { $ } from "../dom.js";
import { jobPage } from "../jobview.js";
import { rig3dPanel } from "../rig3d.js";
import { KINDS } from "../site.js";

const slot = $("#rig3d");
const rig3d = rig3dPanel(slot);
slot.hidden = true; // until a job the 3D rig replays as one run is shown
jobPage({
  page: "run",
  onShow: (id, job) => {
    slot.hidden = KINDS[job.kind].replay !== "run";
    if (!slot.hidden) rig3d.show(id);
  },
});
