"""The viewer as a part of the API process: started in the lifespan, reported in health.

Exactly one process owns the viser server: the API process, which starts it beside
uvicorn. Job-pool workers never import viser. A failure to start it is logged, kept in
:attr:`ViewerService.error` for ``GET /api/v1/health`` and the pages, and the API goes on.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .catalog import DbRunCatalog
from .viewer import RigViewer, embed_url, start_viewer


@dataclass(slots=True)
class ViewerService:
    """The running viewer, or why there is none."""

    viewer: RigViewer | None
    error: str | None
    host: str

    @property
    def port(self) -> int | None:
        """The port viser really got (it moves on when the configured one is taken)."""
        return self.viewer.port if self.viewer is not None else None

    def status(self) -> dict[str, Any]:
        """What health reports: running, port, the page's URL, or the error."""
        if self.viewer is None:
            return {"running": False, "port": None, "url": None, "error": self.error}
        return {
            "running": True,
            "port": self.port,
            "url": embed_url(self.host, self.port),
            "error": None,
        }

    def stop(self) -> None:
        if self.viewer is not None:
            self.viewer.stop()
            self.viewer = None


def start_service(
    *, engine: Any, artifacts_root: Path, host: str, port: int, enabled: bool = True
) -> ViewerService:
    """Start the viewer on the server's database and artifact store."""
    if not enabled:
        return ViewerService(
            viewer=None, error="the 3D view is switched off (RIPPLELAB_VISER)", host=host
        )
    viewer, error = start_viewer(DbRunCatalog(engine, artifacts_root), host=host, port=port)
    return ViewerService(viewer=viewer, error=error, host=host)
