"""Job events (server-sent events): one change feed shared by every stream.

The job manager is the only writer of job rows and publishes each change it commits; a
stream reads the job once (its first event, the whole record) and then sends what
changed. However many clients follow a job, the database is not polled.
"""

from __future__ import annotations

import json
import threading

from sqlalchemy import event
from srvkit import API, submit, wait_job


def _events(text: str) -> list[tuple[str, dict]]:
    out = []
    for block in text.split("\n\n"):
        if block.startswith("event:"):
            head, data = block.split("\n", 1)
            out.append((head.split(": ", 1)[1], json.loads(data.split("data: ", 1)[1])))
    return out


def _follow(client, job_id: int, into: list) -> None:
    with client.stream("GET", f"{API}/jobs/{job_id}/events") as r:
        assert r.status_code == 200
        into.append("".join(r.iter_text()))


def test_streams_do_not_poll_the_database(client):
    """Three clients follow a 1.5 s job: the job table is read once per stream (its
    snapshot), not every 0.2 s by each."""
    engine = client.app.state.engine
    reads: list[str] = []

    def count(conn, cursor, statement, params, context, executemany):
        s = " ".join(statement.upper().split())
        monitor = threading.current_thread().name == "job-monitor"
        if s.startswith("SELECT") and " FROM JOB " in f"{s} " and not monitor:
            reads.append(statement)

    job = submit(client, params={"duration_s": 1.5, "steps": 3})
    wait_job(client, job["id"], states=("running",))
    texts: list[str] = []
    event.listen(engine, "before_cursor_execute", count)
    try:
        threads = [
            threading.Thread(target=_follow, args=(client, job["id"], texts)) for _ in range(3)
        ]
        for t in threads:
            t.start()
        for t in threads:
            t.join(timeout=60)
    finally:
        event.remove(engine, "before_cursor_execute", count)
    assert len(texts) == 3
    for text in texts:
        kinds = [k for k, _ in _events(text)]
        assert kinds[-1] == "end" and kinds.count("progress") >= 2
    # polling every 0.2 s for 1.5 s would read at least 7 times per stream
    assert len(reads) <= 3 + 2, reads


def test_events_after_the_first_carry_what_changed(client):
    job = submit(client, params={"duration_s": 0.6, "steps": 3})
    texts: list[str] = []
    _follow(client, job["id"], texts)
    events = _events(texts[0])
    (kind, first), *rest = events
    assert kind == "progress" and first["params"]["duration_s"] == 0.6
    assert {"id", "kind", "params", "seed", "created_at"} <= set(first)  # a full snapshot
    changes = [d for k, d in rest if k == "progress"]
    assert changes, events
    for d in changes:
        assert {"id", "state", "progress", "message"} <= set(d)
        assert "params" not in d and "kind" not in d  # not the whole record again
    assert changes[-1]["state"] == "succeeded" and changes[-1]["progress"] == 100.0
    assert "finished_at" in changes[-1]
    assert rest[-1] == ("end", {"state": "succeeded"})
    progress = [d["progress"] for d in changes if d["state"] == "running"]
    assert progress == sorted(progress) and len(set(progress)) >= 2  # it moved while running
