// On-line: the figures of a succeeded on-line PTD job (GET /figures/jobs/{id}).

import { jobPage } from "../jobview.js";

jobPage({ page: "online" });
