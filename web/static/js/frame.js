// The page frame: the header with the navigation (the server's PAGES, from its job-kind
// registry), the page's ready mark and its busy spinner.

import { h } from "./dom.js";
import { PAGES } from "./site.js";

/** Header with the navigation; `active` is the page's path name ("" for home). */
export function frame(active) {
  const nav = h(
    "nav",
    { "aria-label": "Pages" },
    h("ul", {}, PAGES.map(([path, label]) =>
      h("li", {}, h("a", { href: `/${path}`, "aria-current": path === active ? "page" : null }, label)))),
  );
  const bar = h(
    "header",
    { class: "topbar" },
    h("a", { class: "brand", href: "/" }, "ripple", h("span", {}, "lab")),
    nav,
    h("span", { id: "busy", class: "spinner", role: "img", "aria-label": "loading" }),
    h("a", { class: "apidocs", href: "/docs", title: "API docs (Swagger UI)" }, "API", h("span", { class: "long" }, " docs")),
  );
  document.body.prepend(bar);
  const cur = nav.querySelector('[aria-current="page"]');
  if (cur && nav.scrollWidth > nav.clientWidth) {
    // the tab's place in the scrolling nav (offsetLeft counts from the header, brand
    // included), centred in the nav's visible width
    const left = cur.getBoundingClientRect().left - nav.getBoundingClientRect().left + nav.scrollLeft;
    nav.scrollLeft = Math.max(0, left - (nav.clientWidth - cur.offsetWidth) / 2);
  }
}

/** Mark the page's first view as drawn (or refused): `body[data-ready="1"]`, `rl:ready`. */
export function ready() {
  if (document.body.dataset.ready === "1") return;
  document.body.dataset.ready = "1";
  document.dispatchEvent(new Event("rl:ready"));
}

let busyCount = 0;
/** Mark the page busy while `promise` runs (the spinner in the header). */
export async function busy(promise) {
  busyCount += 1;
  document.body.dataset.busy = "1";
  try {
    return await promise;
  } finally {
    busyCount -= 1;
    if (busyCount === 0) document.body.dataset.busy = "0";
  }
}

/** A page's label in the navigation ("run" -> "Run"); the path itself when not listed. */
export function pageLabel(path) {
  const entry = PAGES.find(([p]) => p === path);
  return entry ? entry[1] : path;
}
