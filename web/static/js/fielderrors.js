// Field errors: an API field error (an entry of FastAPI's 422 `detail`) in words, shown
// beside its form control (aria-invalid, aria-describedby) and cleared.

import { h } from "./dom.js";

/** An API field error (one entry of FastAPI's 422 `detail`) in words for beside the field. */
export function errorWords(d) {
  const msg = String((d && d.msg) || "invalid value").replace(/^Value error,\s*/i, "");
  const t = (d && d.type) || "";
  let m;
  if (t === "missing") return "Required.";
  if ((m = msg.match(/at least (\d+) items?.*?not (\d+)/))) return `Give at least ${m[1]} values (${m[2]} given).`;
  if ((m = msg.match(/at most (\d+) items?.*?not (\d+)/))) return `Give at most ${m[1]} values (${m[2]} given).`;
  if ((m = msg.match(/^Input should be (greater|less) than( or equal to)? (\S+)$/))) {
    const sym = m[1] === "greater" ? (m[2] ? "≥" : ">") : (m[2] ? "≤" : "<");
    return `Must be ${sym} ${m[3]}.`;
  }
  if (/^(float|int)_(type|parsing)$/.test(t) || t === "int_from_float") {
    return t.startsWith("int") ? "Must be a whole number." : "Must be a number.";
  }
  const text = msg[0].toUpperCase() + msg.slice(1);
  return /[.!?]$/.test(text) ? text : `${text}.`;
}

/** Show `text` beside a form control (in its .field or fieldset): aria-invalid, described. */
export function showFieldError(control, text) {
  if (!control) return;
  const box = control.closest(".field, fieldset") || control.parentElement;
  const id = `${control.id || "field"}-error`;
  let err = box.querySelector(":scope > .field-error");
  if (!err) {
    err = h("span", { class: "field-error", id });
    box.append(err);
  }
  err.textContent = err.textContent ? `${err.textContent} ${text}` : text;
  control.setAttribute("aria-invalid", "true");
  const by = (control.getAttribute("aria-describedby") || "").split(" ").filter(Boolean);
  if (!by.includes(id)) control.setAttribute("aria-describedby", [...by, id].join(" "));
  const fold = control.closest("details");
  if (fold) fold.open = true;
}

/** Remove a control's field error. */
export function clearFieldError(control) {
  if (!control) return;
  const box = control.closest(".field, fieldset") || control.parentElement;
  const err = box && box.querySelector(":scope > .field-error");
  if (err) {
    const by = (control.getAttribute("aria-describedby") || "").split(" ").filter((x) => x && x !== err.id);
    if (by.length) control.setAttribute("aria-describedby", by.join(" "));
    else control.removeAttribute("aria-describedby");
    err.remove();
  }
  control.removeAttribute("aria-invalid");
}
