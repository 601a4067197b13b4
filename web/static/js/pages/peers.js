// Peers: the figures of a succeeded peers job (GET /figures/jobs/{id}): the drives' own
// calibrations beside PTD.

import { jobPage } from "../jobview.js";

jobPage({ page: "peers" });
