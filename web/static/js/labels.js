// A job parameter's label for people: the schema's own title where it has one, else words
// for its name, with its unit (from the name's suffix or the description).

function words(name) {
  return name.replace(/_/g, " ");
}

/** Labels of parameter names whose schema gives no title of its own (pydantic's default
 * title is the name capitalised, "Tau Ref"); their units are added by unitOf. */
const LABELS = {
  tau_ref: "Torque set-point",
  torques: "Torque set-points",
  f_hz: "Speed",
  speeds_hz: "Speeds",
  star: "Star constraint (eq. 2.28)",
  method: "PRCW method",
  motor: "Motor",
  motor_id: "Stored motor (id)",
  estimate: "Controller's estimate of the motor",
  revs: "Logged revolutions",
  L: "L: back-EMF harmonics (FDM)",
  N: "N: current harmonics (FDM)",
  n: "Samples",
  duration_s: "Duration",
  steps: "Progress reports",
  fail: "Fail at the end",
  crash: "Crash the worker",
  threshold_pct: "Threshold",
  n_points: "Points per sweep",
  grid_points: "Grid points per axis",
  grids: "Contour grids",
  log_artifact_id: "Rig log (artifact id)",
  emf_artifact_id: "Back EMF (artifact id)",
  pole_pairs: "Pole pairs",
  encoder_states: "Encoder states",
  epsilon: "System gain ε",
  sensor: "Torque sensor",
  model: "Cogging model",
  source: "Source",
  name: "Name",
  configurations: "Configurations",
  induced: "Induced-error check (Table 7.1)",
  draws: "Rigs drawn",
  motors: "Motors",
  setpoints: "Set-points S",
  search: "Search the shortest test",
};

const UNITS = ["Nm", "Hz", "A", "V", "s", "deg", "%", "rad/s", "V·s/rad"];

/** The unit of a parameter: from its name's suffix (_hz, _A, _s, _pct, _deg; tau and torques
 * are in Nm), else from a unit in parentheses closing its description ("Speed (Hz)."). */
export function unitOf(name, description = "") {
  if (/_hz$/i.test(name)) return "Hz";
  if (/^tau(_|$)/.test(name) || name === "torques" || /_nm$/i.test(name)) return "Nm";
  if (/_A$/.test(name)) return "A";
  if (/_s$/.test(name)) return "s";
  if (/_pct$/.test(name)) return "%";
  if (/_deg$/.test(name)) return "deg";
  const m = String(description || "").match(/\(([^()]+)\)\.?\s*$/);
  return m && UNITS.includes(m[1].trim()) ? m[1].trim() : null;
}

/** Two texts saying the same words (case, punctuation and a closing unit aside). */
export const same = (a, b) => {
  const norm = (x) => String(x || "").toLowerCase().replace(/\s*\([^()]*\)\s*\.?\s*$/, "").replace(/[^a-z0-9]+/g, " ").trim();
  return Boolean(a) && norm(a) === norm(b);
};

const autoTitle = (name) => name.split("_").filter(Boolean).map((w) => w[0].toUpperCase() + w.slice(1)).join(" ");

/** A parameter's label for people, with its unit: the schema's own title where it has one,
 * else the table above, else a short description, else the name in words; and whether the
 * description was used for it (then it is not repeated as help). */
export function labelOf(name, s = {}, description = "") {
  const unit = unitOf(name, description);
  const desc = String(description || "").trim();
  let base;
  let fromHelp = false;
  const title = typeof s.title === "string" ? s.title.trim() : "";
  if (title && title.toLowerCase() !== autoTitle(name).toLowerCase() && title.toLowerCase() !== words(name).toLowerCase()) {
    base = title;
  } else if (LABELS[name]) {
    base = name === "tau_ref" && s.type === "array" ? "Torque set-points" : LABELS[name];
  } else if (desc && desc.length <= 40 && !/[.;:]\s+\S/.test(desc)) {
    base = desc.replace(/\.$/, "").replace(/\s*\([^()]*\)$/, "").replace(/,\s*\S+$/, (m) => (unit && m.includes(unit) ? "" : m));
    fromHelp = true;
  } else {
    const w = words(name.replace(/_(hz|A|s|pct|deg|nm)$/i, ""));
    base = w[0].toUpperCase() + w.slice(1);
  }
  const text = unit && !base.includes(`(${unit})`) ? `${base} (${unit})` : base;
  return { text, fromHelp };
}
