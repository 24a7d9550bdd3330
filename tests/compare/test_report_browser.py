"""report.html in a real browser: headless Chromium decodes every plot and finds the tables.

A copy of the report gets a small inline script that, once the page has
loaded, writes what the browser sees (each image's natural size, the
tables' row counts) into a ``<pre id="browser-check">`` element; Chromium's
``--dump-dom`` prints the resulting DOM. The shipped report itself has no
script.

Chromium is required: where it is missing this test fails and says so
(install Debian's ``chromium`` package, as ``tools/test.sh`` does).
"""

import html
import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from compare import compare_beds, write_report
from tests.compare.beds import sphere_bed

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--disable-extensions", "--virtual-time-budget=10000"]

PROBE = """
<script>
window.addEventListener('load', function () {
  var imgs = Array.prototype.map.call(document.querySelectorAll('img'), function (im) {
    return {id: im.id, complete: im.complete, w: im.naturalWidth, h: im.naturalHeight};
  });
  var tables = {};
  Array.prototype.forEach.call(document.querySelectorAll('table'), function (t) {
    tables[t.id] = t.querySelectorAll('tbody tr').length;
  });
  var pre = document.createElement('pre');
  pre.id = 'browser-check';
  pre.textContent = JSON.stringify({images: imgs, tables: tables, title: document.title});
  document.body.appendChild(pre);
});
</script>
"""


def chromium() -> str:
    for name in ("chromium", "chromium-browser", "/usr/bin/chromium"):
        path = shutil.which(name)
        if path:
            return path
    pytest.fail("headless Chromium is required for the report browser check but was not found "
                "(looked for chromium, chromium-browser, /usr/bin/chromium); install Debian's "
                "'chromium' package (apt-get install -y chromium), as tools/test.sh does")


def browser_view(page: Path, tmp_path: Path) -> dict:
    probe = tmp_path / "probe.html"
    text = page.read_text(encoding="utf-8")
    assert "</body>" in text
    probe.write_text(text.replace("</body>", PROBE + "</body>"), encoding="utf-8")
    cmd = [chromium(), *FLAGS, f"--user-data-dir={tmp_path / 'chromium-profile'}", "--dump-dom",
           probe.as_uri()]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, f"chromium failed ({proc.returncode}): {proc.stderr[-2000:]}"
    found = re.search(r'<pre id="browser-check">(.*?)</pre>', proc.stdout, re.S)
    assert found, f"the probe script did not run; chromium printed: {proc.stdout[:500]!r} {proc.stderr[-1000:]}"
    return json.loads(html.unescape(found.group(1)))


def test_report_renders_in_chromium(tmp_path):
    meas = sphere_bed(0, source="measured")
    pred = [sphere_bed(1, source="digicgp"), sphere_bed(2, source="digicgp"),
            sphere_bed(3, source="digipac", attempts=2500)]
    files = write_report(compare_beds(meas, pred, n_rings=20), tmp_path / "report", reference=None)
    seen = browser_view(files.html, tmp_path)
    ids = sorted(im["id"] for im in seen["images"])
    assert ids == ["plot-axial", "plot-radial", "plot-slices"]
    for im in seen["images"]:
        assert im["complete"] and im["w"] > 0 and im["h"] > 0, f"image {im['id']} did not decode: {im}"
    # the PNGs' natural sizes are what matplotlib wrote (7 x 4.6 in at 110 dpi for the radial plot)
    radial = next(im for im in seen["images"] if im["id"] == "plot-radial")
    assert (radial["w"], radial["h"]) == (770, 506)
    assert seen["tables"]["table1"] == 1  # no paper bed: our row only
    assert seen["tables"]["errors"] == 2  # DigiCGP, DigiPac
    assert seen["tables"]["provenance"] == 4
    assert seen["title"].startswith("bedscan comparison")


def test_probe_sees_a_broken_image(tmp_path):
    """The check itself: an image that cannot be decoded has natural width 0."""
    page = tmp_path / "broken.html"
    page.write_text("<!DOCTYPE html><html><body><img id='bad' src='data:image/png;base64,iVBORw0KGgoAAAA'>"
                    "<table id='t'><tbody><tr><td>1</td></tr></tbody></table></body></html>")
    seen = browser_view(page, tmp_path)
    assert seen["images"] == [{"id": "bad", "complete": True, "w": 0, "h": 0}]
    assert seen["tables"] == {"t": 1}
