// The pages that show one finished job's figures (Run, Campaign, Sensitivity): a picker of
// the succeeded jobs of their kinds (?job=ID in the URL) and GET /figures/jobs/{id}.

import {
  $, Board, api, busy, fillSelect, fmt, frame, h, jobLabel, list, params, ready, say, setParams,
} from "./common.js";

/** Wire a job page: `kinds` it shows, `page` its nav name, `newKind` the form to link;
 * `onShow(id)` is called with the job shown (the Run page replays it in the 3D view). */
export function jobPage({ page, kinds, newKind, groups = {}, onShow = null }) {
  frame(page);
  const board = new Board($("#board"), { groups });
  const select = $("#job");
  const msg = $("#msg");
  $("#new-link").href = `/jobs?new=${newKind}`;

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

  async function show(id) {
    if (!id) {
      board.clear(`No finished ${kinds.join(" or ")} job yet: start one from the Jobs page.`);
      return;
    }
    setParams({ job: id });
    $("#compare-link").href = `/compare?jobs=${id}`;
    if (onShow) onShow(id);
    try {
      const [job, set] = await busy(Promise.all([api(`/jobs/${id}`), api(`/figures/jobs/${id}`)]));
      describe(job);
      say(msg, "");
      await board.render(set);
    } catch (e) {
      say(msg, e.message, "error");
      board.clear();
    }
  }

  select.addEventListener("change", () => show(select.value));

  (async () => {
    const want = params().job;
    let jobs = [];
    try {
      const all = await Promise.all(kinds.map((k) => list(`/jobs?kind=${k}&state=succeeded`)));
      jobs = all.flat().sort((a, b) => b.id - a.id);
    } catch (e) {
      say(msg, e.message, "error");
      ready();
      return;
    }
    const options = jobs.map((j) => [String(j.id), jobLabel(j, false)]);
    if (want && !options.some(([v]) => v === want)) options.unshift([want, `#${want}`]);
    fillSelect(select, options, want);
    select.disabled = !options.length;
    await show(select.value);
    ready();
  })();
}
