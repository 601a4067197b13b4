// Campaign: the figures of a succeeded campaign or tolerance job (GET /figures/jobs/{id}).

import { jobPage } from "../jobview.js";

// the speed x torque surfaces (one WebGL chart) and the harmonic comparisons each share a card
jobPage({
  page: "campaign",
  kinds: ["campaign", "tolerance"],
  newKind: "campaign",
  groups: {
    surface_: "Surface: stage and configuration",
    harmonics_: "Configuration",
    currents_: "Set-point",
  },
});
