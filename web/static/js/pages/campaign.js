// Campaign: the figures of a succeeded campaign or tolerance job (GET /figures/jobs/{id}).

import { jobPage } from "../jobview.js";

jobPage({ page: "campaign", kinds: ["campaign", "tolerance"], newKind: "campaign" });
