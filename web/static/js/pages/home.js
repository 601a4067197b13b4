// Home: the workflow's pages, the latest jobs and the server's health.

import { api } from "../api.js";
import { $, h } from "../dom.js";
import { frame, ready } from "../frame.js";
import { duration } from "../jobs.js";
import { RESULT_PAGE } from "../site.js";
import { simpleTable } from "../tables.js";

frame("");

(async () => {
  try {
    const [health, jobs] = await Promise.all([api("/health"), api("/jobs?limit=8")]);
    $("#health").replaceChildren(h("dl", { class: "kv" }, [
      ["version", health.version], ["database", `${health.database} (${health.journal_mode})`],
      ["job pool", `${health.workers} ${health.executor} workers, ${health.active_jobs} active`],
      ["job kinds", health.kinds.join(", ")],
    ].flatMap(([k, v]) => [h("dt", {}, k), h("dd", {}, v)])));
    $("#recent").replaceChildren(jobs.data.length
      ? simpleTable(["job", "kind", "state", "duration"], jobs.data.map((j) => [
        j.state === "succeeded" && RESULT_PAGE[j.kind] ? h("a", { href: `/${RESULT_PAGE[j.kind]}?job=${j.id}` }, `#${j.id}`) : `#${j.id}`,
        j.kind, h("span", { class: `state ${j.state}` }, j.state), duration(j)]))
      : h("p", { class: "muted" }, "No job yet: start one on the Jobs page."));
  } catch (e) {
    $("#health").append(h("div", { class: "msg error", role: "alert" }, e.message));
  }
  ready();
})();
