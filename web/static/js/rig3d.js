// The 3D rig (viser) embedded in a page: an iframe on the viewer's own port, opened on the
// runs the page shows. The viewer reads its runs from the websocket URL it is handed
// (?run=ID&compare=ID), so the iframe is reloaded when the page's selection changes.
// GET /api/v1/health says whether the viewer runs and on which port it really got.

import { API } from "./api.js";
import { h } from "./dom.js";

let status = null;

async function viewerStatus() {
  if (status) return status;
  try {
    const r = await fetch(`${API}/health`);
    status = (await r.json()).viewer || { running: false, error: "the server reports no viewer" };
  } catch (e) {
    status = { running: false, error: `health check failed: ${e.message}` };
  }
  return status;
}

/** The viewer's page for `run` (and `compare` beside it), on this page's host. */
export function viewerUrl(port, run, compare) {
  const host = window.location.hostname;
  const q = new URLSearchParams();
  if (run) q.set("run", run);
  if (compare) q.set("compare", compare);
  const ws = `ws://${host}:${port}/${q.toString() ? "?" + q : ""}`;
  return `${window.location.protocol}//${host}:${port}/?${new URLSearchParams({ websocket: ws })}`;
}

/** A "3D rig" panel in `root`; call `.show(run, compare)` whenever the selection changes. */
export function rig3dPanel(root) {
  const note = h("p", { class: "muted small" });
  const frameBox = h("div", { class: "rig3d-frame" });
  const link = h("a", { class: "small", target: "_blank", rel: "noopener" }, "open on its own");
  root.replaceChildren(
    h("div", { class: "panel rig3d" },
      h("div", { class: "rig3d-head" }, h("h2", {}, "3D rig (figs 6.1, 6.2, A.1)"), link),
      note, frameBox),
  );
  let shown = null;
  return {
    async show(run, compare) {
      const st = await viewerStatus();
      if (!st.running) {
        note.textContent = `The 3D view is not available: ${st.error || "not running"}.`;
        frameBox.replaceChildren();
        link.hidden = true;
        return;
      }
      const url = viewerUrl(st.port, run, compare);
      link.hidden = false;
      link.href = url;
      note.textContent = run
        ? "Press Play in the viewer's panel; the sensors are coloured by their force, the " +
          "arrow is the pulsating torque, the bars are the phase currents (solid) and " +
          "their references (wire)."
        : "Choose a rig run to replay it.";
      if (url === shown) return;
      shown = url;
      frameBox.replaceChildren(
        h("iframe", { src: url, title: "3D view of the test rig", loading: "lazy" }),
      );
    },
  };
}
