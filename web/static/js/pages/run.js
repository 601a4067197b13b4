// Run: the figures of a succeeded rig job (GET /figures/jobs/{id}).

import { $ } from "../common.js";
import { jobPage } from "../jobview.js";
import { rig3dPanel } from "../rig3d.js";

const rig3d = rig3dPanel($("#rig3d"));
jobPage({ page: "run", kinds: ["rig"], newKind: "rig", onShow: (id) => rig3d.show(id) });
