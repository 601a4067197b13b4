// Sensitivity: the figures of a succeeded sensitivity job (GET /figures/jobs/{id}).

import { jobPage } from "../jobview.js";

jobPage({ page: "sensitivity" });
