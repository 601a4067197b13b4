// A form generated from a job kind's JSON schema (GET /api/v1/jobs/kinds): one labelled
// control per parameter, read back into the parameters object the API validates.

import { h } from "./dom.js";
import { clearFieldError, errorWords, showFieldError } from "./fielderrors.js";
import { labelOf, same } from "./labels.js";

function resolve(schema, root) {
  if (schema && schema.$ref) {
    const name = schema.$ref.split("/").pop();
    return { ...((root.$defs || {})[name] || {}), ...schema, $ref: undefined };
  }
  return schema || {};
}

/** The schema without its `null` alternative, and whether null is allowed. */
function nonNull(schema, root) {
  const s = resolve(schema, root);
  const alts = s.anyOf || s.oneOf;
  if (!alts) return { s, nullable: false };
  const rest = alts.filter((a) => a.type !== "null");
  const nullable = rest.length < alts.length;
  if (rest.length === 1) return { s: { ...resolve(rest[0], root), description: s.description, default: s.default, title: s.title }, nullable };
  return { s: { ...s, anyOf: rest }, nullable };
}

function enumOf(s, root) {
  if (Array.isArray(s.enum)) return s.enum;
  if (s.const !== undefined) return [s.const];
  const alts = s.anyOf || s.oneOf;
  if (alts && alts.every((a) => resolve(a, root).const !== undefined)) return alts.map((a) => resolve(a, root).const);
  return null;
}

/** Build the form's controls for `kind` into `root`; returns {read()} -> params (throws Error
 * naming the field on unreadable input). */
export function buildForm(container, kind) {
  const schema = kind.params_schema || {};
  const props = schema.properties || {};
  const required = new Set(schema.required || []);
  const readers = [];
  const fields = new Map(); // name -> {label, control, box}
  const idp = `f-${kind.name}`;
  container.replaceChildren();
  // parameters that may stay unset (a stored motor, an estimate, FDM limits) fold away
  const more = h("div", {});
  const moreBox = h("details", { class: "more" }, h("summary", {}, "More parameters"), more);

  for (const [name, raw] of Object.entries(props)) {
    const { s, nullable } = nonNull(raw, schema);
    const id = `${idp}-${name}`;
    const desc = s.description || raw.description;
    const title = labelOf(name, { ...s, title: raw.title || s.title }, desc);
    // the description as help, unless the label says it already ("Speed (Hz)." under "Speed (Hz)")
    const help = title.fromHelp || same(desc, title.text) ? null : desc;
    const helpId = help ? `${id}-help` : null;
    const label = `${title.text}${required.has(name) ? " *" : ""}`;
    const def = raw.default !== undefined ? raw.default : s.default;
    const choices = enumOf(s, schema);
    const type = s.type;
    let field;
    let read;

    if (type === "boolean") {
      const input = h("input", { type: "checkbox", id, name, "aria-describedby": helpId });
      input.checked = Boolean(def);
      field = h("div", { class: "field" },
        h("label", { class: "check", for: id }, input, title.text),
        help ? h("span", { class: "help", id: helpId }, help) : null);
      read = () => input.checked;
    } else if (choices && type !== "array") {
      const select = h("select", { id, name, "aria-describedby": helpId },
        nullable || (!required.has(name) && def === undefined) ? h("option", { value: "" }, "(default)") : null,
        choices.map((c) => h("option", { value: String(c) }, String(c))));
      if (def !== undefined && def !== null) select.value = String(def);
      field = h("div", { class: "field" }, h("label", { for: id }, label), select,
        help ? h("span", { class: "help", id: helpId }, help) : null);
      read = () => (select.value === "" ? undefined : choices.find((c) => String(c) === select.value));
    } else if (type === "array" && enumOf(resolve(s.items, schema), schema)) {
      const opts = enumOf(resolve(s.items, schema), schema);
      const chosen = new Set(def || []);
      const boxes = opts.map((o, k) => {
        const cb = h("input", { type: "checkbox", id: `${id}-${k}`, value: String(o) });
        cb.checked = chosen.has(o);
        return [o, cb];
      });
      field = h("fieldset", { id, "aria-describedby": helpId },
        h("legend", {}, label),
        h("div", { class: "checks" }, boxes.map(([o, cb]) => h("label", { class: "check", for: cb.id }, cb, String(o)))),
        help ? h("span", { class: "help", id: helpId }, help) : null);
      read = () => {
        const v = boxes.filter(([, cb]) => cb.checked).map(([o]) => o);
        return v.length ? v : undefined;
      };
    } else if (type === "array" && ["number", "integer"].includes(resolve(s.items, schema).type)) {
      const input = h("input", {
        type: "text", id, name, inputmode: "decimal", "aria-describedby": helpId,
        placeholder: "comma-separated numbers",
      });
      if (Array.isArray(def)) input.value = def.join(", ");
      field = h("div", { class: "field" }, h("label", { for: id }, label), input,
        h("span", { class: "help", id: helpId }, `${help ? `${help} ` : ""}Comma-separated.`));
      read = () => {
        const t = input.value.trim();
        if (!t) return nullable || !required.has(name) ? undefined : [];
        const v = t.split(/[\s,;]+/).filter(Boolean).map(Number);
        if (v.some((x) => !Number.isFinite(x))) throw new Error(`${title.text}: not a list of numbers`);
        return v;
      };
    } else if (type === "number" || type === "integer") {
      const attrs = { type: "number", id, name, "aria-describedby": helpId, step: type === "integer" ? "1" : "any" };
      if (s.minimum !== undefined) attrs.min = s.minimum;
      if (s.maximum !== undefined) attrs.max = s.maximum;
      const input = h("input", attrs);
      if (def !== undefined && def !== null) input.value = String(def);
      const range = [
        s.minimum !== undefined ? `≥ ${s.minimum}` : s.exclusiveMinimum !== undefined ? `> ${s.exclusiveMinimum}` : null,
        s.maximum !== undefined && s.maximum < 1e12 ? `≤ ${s.maximum}` : s.exclusiveMaximum !== undefined ? `< ${s.exclusiveMaximum}` : null,
      ].filter(Boolean).join(", ");
      const text = [help, range && `(${range})`, nullable ? "Empty: not set." : null].filter(Boolean).join(" ");
      field = h("div", { class: "field" }, h("label", { for: id }, label), input,
        text ? h("span", { class: "help", id: helpId || `${id}-help` }, text) : null);
      if (!helpId && text) input.setAttribute("aria-describedby", `${id}-help`);
      read = () => {
        if (input.value.trim() === "") return undefined;
        const v = Number(input.value);
        if (!Number.isFinite(v)) throw new Error(`${title.text}: not a number`);
        return v;
      };
    } else if (type === "string") {
      const input = h("input", { type: "text", id, name, "aria-describedby": helpId });
      if (def !== undefined && def !== null) input.value = String(def);
      field = h("div", { class: "field" }, h("label", { for: id }, label), input,
        help ? h("span", { class: "help", id: helpId }, help) : null);
      read = () => (input.value === "" ? undefined : input.value);
    } else {
      // an object or a union of objects (a motor description): JSON text
      const area = h("textarea", { id, name, rows: 3, spellcheck: "false", "aria-describedby": `${id}-help` });
      if (def !== undefined && def !== null) area.value = JSON.stringify(def);
      const alts = (s.anyOf || []).map((a) => resolve(a, schema).title).filter(Boolean);
      const text = `${help ? `${help} ` : ""}JSON${alts.length ? ` (${alts.join(" or ")})` : ""}${
        name === "motor" || name === "estimate" ? ', e.g. {"preset": "cdu"}' : ""}; empty: the default.`;
      field = h("div", { class: "field" }, h("label", { for: id }, label), area,
        h("span", { class: "help", id: `${id}-help` }, text));
      read = () => {
        const t = area.value.trim();
        if (!t) return undefined;
        try {
          return JSON.parse(t);
        } catch (e) {
          throw new Error(`${title.text}: not valid JSON (${e.message})`);
        }
      };
    }
    const optional = !required.has(name) && (nullable || (def === undefined && !["boolean"].includes(type)));
    (optional ? more : container).append(field);
    readers.push([name, read]);
    fields.set(name, { label: title.text, control: field.querySelector("input, select, textarea") || field, box: field });
  }
  if (more.children.length) container.append(moreBox);

  const errorControl = (f) => (f.box.tagName === "FIELDSET" ? f.box : f.control);

  return {
    /** Remove the field errors shown by showErrors. */
    clearErrors() {
      for (const f of fields.values()) clearFieldError(errorControl(f));
    },
    /** Show API field errors (422 `detail` entries whose loc is ["body", "params", name, …])
     * beside their fields; returns `shown` (one line per error, naming the field) and
     * `unmatched` (errors that name no field of this form). */
    showErrors(detail) {
      const shown = [];
      const unmatched = [];
      const perField = new Map();
      for (const d of detail || []) {
        const loc = (d.loc || []).slice((d.loc || [])[0] === "body" ? 1 : 0);
        const path = loc[0] === "params" ? loc.slice(1) : loc;
        const f = fields.get(String(path[0]));
        const sub = path.slice(1).map((x) => (typeof x === "number" ? `value ${x + 1}` : x)).join(" ");
        const text = `${sub ? `${sub}: ` : ""}${errorWords(d)}`;
        if (!f) {
          unmatched.push(`${path.join(".") || "params"}: ${errorWords(d)}`);
          continue;
        }
        const seen = perField.get(path[0]) || [];
        if (seen.includes(text) || seen.length >= 3) continue;
        seen.push(text);
        perField.set(path[0], seen);
        showFieldError(errorControl(f), text);
        shown.push(`${f.label} (${path[0]}): ${text}`);
      }
      return { shown, unmatched };
    },
    read() {
      const out = {};
      for (const [name, read] of readers) {
        const v = read();
        if (v !== undefined) out[name] = v;
      }
      return out;
    },
  };
}
