// Run: the figures of a succeeded rig job (GET /figures/jobs/{id}).

import { jobPage } from "../jobview.js";

jobPage({ page: "run", kinds: ["rig"], newKind: "rig" });
