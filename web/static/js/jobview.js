// The pages that show one finished job's figures (Run, Campaign, Sensitivity, Production): a
// picker of the succeeded jobs of the page's kinds (PAGE_KINDS of the server's registry;
// ?job=ID in the URL) and GET /figures/jobs/{id}.

import { api, figureSource, list } from "./api.js";
import { Board } from "./board.js";
import { $, fillSelect, fmt, h, say } from "./dom.js";
import { busy, frame, pageLabel, ready } from "./frame.js";
import { jobLabel, kindName, kindWords } from "./jobs.js";
import { PAGE_KINDS, RESULT_PAGE } from "./site.js";
import { params, setParams } from "./url.js";

/** Wire the job page `page` (its nav name): it shows the jobs of the kinds the registry puts
 * on it, and its "New job" link opens the form of the first of them; `onShow(id, job)` is
 * called with the job shown (the Run and Campaign pages replay it in the 3D view). */
export function jobPage({ page, groups = {}, onShow = null }) {
  const kinds = PAGE_KINDS[page] || [];
  frame(page);
  const board = new Board($("#board"), { groups });
  const select = $("#job");
  const msg = $("#msg");
  if (kinds.length) $("#new-link").href = `/jobs?new=${kinds[0]}`;

  function describe(job) {
    const p = job.params || {};
    const rows = Object.entries(p)
      .filter(([k, v]) => v !== null && k !== "files" && typeof v !== "object")
      .map(([k, v]) => [k.replace(/_/g, " "), fmt(v)]);
    for (const [k, v] of Object.entries(p)) {
      if (Array.isArray(v)) rows.push([k.replace(/_/g, " "), v.map((x) => fmt(x)).join(", ")]);
      else if (v && typeof v === "object" && k !== "files") {
        const clean = Object.fromEntries(Object.entries(v).filter(([, x]) => x !== null));
        const text = clean.preset && Object.keys(clean).length === 1 ? `preset ${clean.preset}` : JSON.stringify(clean);
        rows.push([k.replace(/_/g, " "), text]);
      }
    }
    rows.push(["seed", fmt(job.seed)]);
    $("#job-info").replaceChildren(h("dl", { class: "kv" }, rows.flatMap(([k, v]) => [h("dt", {}, k), h("dd", {}, v)])));
  }

  /** Show job `id` (its row from `asked` when already asked for): its parameters, then its
   * figures, the first chart before the others (Board.show). */
  async function show(id, asked = null) {
    if (!id) {
      const what = kinds.map(kindName).join(" or ");
      board.clear(`No finished ${what} yet: start one from the Jobs page.`);
      return;
    }
    const row = asked || api(`/jobs/${id}`);
    // the figures are asked for beside the job's row, drawn once it says the job is ours
    const ours = row.then((job) => kinds.includes(job.kind), () => false);
    const shown = board.show(figureSource(`/figures/jobs/${id}`), { until: ours });
    shown.catch(() => {}); // awaited below, once the row is in
    setParams({ job: id });
    $("#compare-link").href = `/compare?jobs=${id}`;
    try {
      const job = await busy(row);
      if (!kinds.includes(job.kind)) {
        await wrongKind(job);
        return;
      }
      if (onShow) onShow(id, job);
      describe(job);
      say(msg, "");
      await busy(shown);
    } catch (e) {
      say(msg, e.message, "error");
      board.clear();
    }
  }

  let listed = Promise.resolve();

  /** A job of another kind asked for (?job=ID): say so and link the page that shows it. */
  async function wrongKind(job) {
    await listed;
    const here = kinds.map(kindWords).join(" or ");
    const other = RESULT_PAGE[job.kind];
    say(msg, `Job ${job.id} is ${kindWords(job.kind)}, not ${here}.`, "error");
    if (other && other !== page) {
      msg.append(" ", h("a", { href: `/${other}?job=${job.id}` }, `Open it on the ${pageLabel(other)} page`), ".");
    }
    $("#job-info").replaceChildren();
    const opt = Array.from(select.options).find((o) => o.value === String(job.id));
    if (opt) opt.textContent = `#${job.id} ${job.kind} (not ${here})`;
    board.clear(`Nothing to show here: job ${job.id} is ${kindWords(job.kind)}.`);
  }

  select.addEventListener("change", () => show(select.value));

  /** The picker's jobs; false when they cannot be listed (the error said). */
  async function fillPicker(want) {
    let jobs = [];
    try {
      const all = await Promise.all(kinds.map((k) => list(`/jobs?kind=${k}&state=succeeded`)));
      jobs = all.flat().sort((a, b) => b.id - a.id);
    } catch (e) {
      say(msg, e.message, "error");
      return false;
    }
    const options = jobs.map((j) => [String(j.id), jobLabel(j, false)]);
    if (want && !options.some(([v]) => v === want)) options.unshift([want, `#${want}`]);
    fillSelect(select, options, want);
    select.disabled = !options.length;
    return true;
  }

  (async () => {
    const want = params().job;
    if (!want) {
      if (await fillPicker()) await show(select.value);
      ready();
      return;
    }
    // a job named in the URL: its row and figures are asked for beside the picker's list
    const picker = fillPicker(want);
    listed = picker;
    await Promise.all([picker, show(want, api(`/jobs/${want}`))]);
    ready();
  })();
}
