// Production: the figures of a succeeded production-line job (GET /figures/jobs/{id}).

import { jobPage } from "../jobview.js";

jobPage({ page: "production" });
