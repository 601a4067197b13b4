// Run: the figures of a succeeded rig job (GET /figures/jobs/{id}).

import { $ } from "../common.js";
import { jobPage } from "../jobview.js";
import { rig3dPanel } from "../rig3d.js";

const slot = $("#rig3d");
const rig3d = rig3dPanel(slot);
slot.hidden = true; // until a rig run is shown (not for a job of another kind)
jobPage({
  page: "run",
  kinds: ["rig"],
  newKind: "rig",
  onShow: (id) => {
    slot.hidden = false;
    rig3d.show(id);
  },
});
