// URL state: the view of a page in its query string, so that a link reproduces it.

/** The query string as an object of strings. */
export function params() {
  return Object.fromEntries(new URLSearchParams(location.search));
}

/** Put `state` in the query string (empty values dropped), so a link reproduces the view. */
export function setParams(state, { push = false } = {}) {
  const q = new URLSearchParams();
  for (const [k, v] of Object.entries(state)) {
    if (v === undefined || v === null || v === "" || (Array.isArray(v) && !v.length)) continue;
    q.set(k, Array.isArray(v) ? v.join(",") : String(v));
  }
  const s = q.toString();
  const url = `${location.pathname}${s ? `?${s}` : ""}`;
  if (url === `${location.pathname}${location.search}`) return;
  if (push) history.pushState(null, "", url);
  else history.replaceState(null, "", url);
}

/** setParams once the frame being drawn is on screen: a history update holds the main
 * thread for milliseconds (the browser's address, history and icon follow it), which a
 * redraw need not wait for. The latest state asked for is the one set. */
let later = null;
export function setParamsAfterPaint(state) {
  const first = later === null;
  later = state;
  if (!first) return;
  requestAnimationFrame(() => setTimeout(() => {
    const s = later;
    later = null;
    setParams(s);
  }, 0));
}

export const csvList = (s) => (s ? String(s).split(",").map((x) => x.trim()).filter(Boolean) : []);
