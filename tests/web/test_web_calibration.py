"""The Calibration page in chromium: uploaded logs run a calibration that recovers Table 7.1's
current errors; a log the API refuses shows the API's own message and creates nothing; every
export format downloads."""

from __future__ import annotations

import httpx
import pytest
from srvkit import API
from webkit import calibration_logs, wait_ready


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    return calibration_logs(tmp_path_factory.mktemp("cal-logs"))


def _counts(base: str) -> dict[str, int]:
    with httpx.Client(base_url=base + API) as c:
        return {w: c.get(f"/{w}").json()["count"] for w in ("jobs", "artifacts", "calibrations")}


def _open(page, base: str, query: str = "") -> None:
    page.goto(f"{base}/calibration{query}", wait_until="domcontentloaded")
    wait_ready(page)


def test_a_log_with_a_missing_column_shows_the_api_message_and_creates_nothing(
    page, web_server, logs, tmp_path
):
    log, emf = logs
    bad = tmp_path / "log-no-torque.csv"
    bad.write_text(log.read_text().replace("torque", "torq", 1))
    before = _counts(web_server.url)
    # what the API says of this upload, asked directly
    files = {"log": ("log-no-torque.csv", bad.read_bytes()), "emf": ("emf.csv", emf.read_bytes())}
    r = httpx.post(f"{web_server.url}{API}/calibrations", files=files)
    assert r.status_code == 400 and "missing column" in r.json()["detail"]
    _open(page, web_server.url)
    page.watch.expected_http.add(400)
    page.set_input_files("#u-log", str(bad))
    page.set_input_files("#u-emf", str(emf))
    page.click("#u-submit")
    msg = page.locator("#upload-msg.error")
    msg.wait_for()
    assert msg.inner_text() == r.json()["detail"]
    assert msg.get_attribute("role") == "alert"
    assert _counts(web_server.url) == before  # no job, no artifact, no calibration
    assert page.watch.problems() == []


def test_uploaded_logs_calibrate_and_every_export_downloads(page, web_server, logs, tmp_path):
    log, emf = logs
    _open(page, web_server.url)
    page.set_input_files("#u-log", str(log))
    page.set_input_files("#u-emf", str(emf))
    page.fill("#u-name", "browser upload")
    page.fill("#u-pp", "8")
    page.click("#u-submit")
    page.locator("#upload-msg.ok").wait_for(timeout=240_000)
    wait = page.locator("#board .js-plotly-plot").first
    wait.wait_for(timeout=120_000)
    cal_id = int(page.locator("#calibration").input_value())
    cal = httpx.get(f"{web_server.url}{API}/calibrations/{cal_id}").json()
    assert cal["name"] == "browser upload"
    # the page shows the recovered Table 7.1 errors (alpha 0.8, 1.118, 1.118; beta 1, -0.5 A)
    info = page.inner_text("#cal-info")
    for v in ("0.8", "1.118", "-0.5"):
        assert v in info, info
    links = page.locator("#exports a")
    formats = links.evaluate_all("els => els.map(e => e.dataset.format)")
    assert {"calibration", "currents-csv", "currents-h", "odrive", "moteus", "ax8000"} <= set(
        formats
    )
    for fmt in formats:
        with page.expect_download() as d:
            page.click(f"#exports a[data-format='{fmt}']")
        path = tmp_path / d.value.suggested_filename
        d.value.save_as(path)
        direct = httpx.get(f"{web_server.url}{API}/calibrations/{cal_id}/export/{fmt}")
        assert direct.status_code == 200, (fmt, direct.text)
        assert path.read_bytes() == direct.content, fmt
    _page_shows_what_the_file_hands_on(page, web_server.url, cal_id)
    assert page.watch.problems() == []


def _page_shows_what_the_file_hands_on(page, base: str, cal_id: int) -> None:
    """The alpha and beta a user copies from the page are the calibration file's: for a
    dynamic sensor its last two columns (divided by epsilon, eq. 5.24), otherwise the
    only two."""
    handed_on = httpx.get(f"{base}{API}/calibrations/{cal_id}/export/calibration").json()
    cells = page.locator("#cal-info table tbody tr").evaluate_all(
        "rows => rows.map(r => [...r.cells].map(c => c.textContent))"
    )
    width = 5 if handed_on["units"] == "true" else 3
    assert len(cells) == 3 and all(len(r) == width for r in cells), cells
    for k, row in enumerate(cells):
        assert float(row[-2]) == pytest.approx(handed_on["alpha"][k], rel=1e-3, abs=1e-3)
        assert float(row[-1]) == pytest.approx(handed_on["beta"][k], rel=1e-3, abs=1e-3)


def test_a_dynamic_sensors_calibration_shows_the_files_values_beside_the_sensors(
    page, web_server, logs
):
    """A dynamic-sensor log with epsilon given: the page shows alpha and beta referred to
    the sensor and, beside them, the values the file and exports hand on (divided by
    epsilon); the latter are the file's."""
    log, emf = logs
    files = {"log": ("log.csv", log.read_bytes()), "emf": ("emf.csv", emf.read_bytes())}
    form = {"name": "dynamic", "pole_pairs": "8", "sensor": "dynamic", "epsilon": "0.8"}
    r = httpx.post(f"{web_server.url}{API}/calibrations", files=files, data=form)
    assert r.status_code == 202, r.text
    job_id = r.json()["id"]
    with httpx.Client(base_url=web_server.url + API) as c:
        for _ in range(600):
            job = c.get(f"/jobs/{job_id}").json()
            if job["state"] in ("succeeded", "failed"):
                break
            page.wait_for_timeout(200)
        assert job["state"] == "succeeded", job
        cal_id = next(
            x["id"] for x in c.get("/calibrations").json()["data"] if x["job_id"] == job_id
        )
    _open(page, web_server.url, f"?calibration={cal_id}")
    page.locator("#cal-info table").wait_for()
    head = page.locator("#cal-info table thead").inner_text()
    assert "sensor" in head and "file" in head, head
    _page_shows_what_the_file_hands_on(page, web_server.url, cal_id)
    assert page.watch.problems() == []


def test_a_calibration_that_does_not_exist_is_said_so(page, web_server):
    """A link to a calibration that is not there says so, rather than silently showing
    another one."""
    # its figures are asked for beside the list of calibrations, before the list says there
    # is none of that id: the server's 404 to them is expected, and nothing is drawn
    page.watch.expected_http.add(404)
    _open(page, web_server.url, "?calibration=999999")
    msg = page.locator("#msg")
    assert "no calibration #999999" in msg.inner_text()
    assert page.watch.problems() == []
