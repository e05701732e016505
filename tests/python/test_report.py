"""The study report opened in a real browser (headless Chromium).

Runs the ``tether`` binary (``$TETHER_BIN``, else ``target/release/tether``) on the small demo
study (``results/report/demo.toml``), writes ``tether study report``, then:

- checks every PNG beside the page: a PNG signature, non-empty, and the width and height the
  page's ``<img>`` tag gives;
- loads the page in headless Chromium with a script appended that writes, after the load
  event, each image's ``complete`` flag and ``naturalWidth`` x ``naturalHeight`` into the DOM,
  and reads them back with ``--dump-dom`` (a broken image has natural size 0);
- takes a screenshot, then loads the screenshot itself (as a data URI) into a canvas in the
  browser and counts the pixels that are not background: a blank page fails.

Chromium is Debian's ``chromium`` (installed by scripts/test.sh); it runs with a fresh
profile, no sandbox (CI runs as root) and no network features, so the machine needs no
network. A missing browser is a failure, not a skip.
"""

from __future__ import annotations

import base64
import html
import os
import pathlib
import re
import shutil
import struct
import subprocess
import tempfile

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]

CHROME_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--hide-scrollbars",
]

IMG_PROBE = """
<script>
window.addEventListener("load", () => {
  const lines = Array.from(document.images).map(
    (i) => i.getAttribute("src") + " " + i.complete + " " + i.naturalWidth + "x" + i.naturalHeight);
  const pre = document.createElement("pre");
  pre.id = "imgcheck";
  pre.textContent = lines.join("\\n");
  document.body.appendChild(pre);
  const t = document.createElement("pre");
  t.id = "textlength";
  t.textContent = String(document.body.innerText.length);
  document.body.appendChild(t);
});
</script>
"""

PIXEL_PROBE = """<!DOCTYPE html><html><body>
<img id="shot" src="data:image/png;base64,{data}">
<pre id="pixels"></pre>
<script>
window.addEventListener("load", () => {{
  const img = document.getElementById("shot");
  const c = document.createElement("canvas");
  c.width = img.naturalWidth; c.height = img.naturalHeight;
  const g = c.getContext("2d");
  g.drawImage(img, 0, 0);
  const d = g.getImageData(0, 0, c.width, c.height).data;
  let ink = 0, total = 0;
  for (let i = 0; i < d.length; i += 4 * 7) {{
    total++;
    if (d[i] < 200 || d[i + 1] < 200 || d[i + 2] < 200) ink++;
  }}
  document.getElementById("pixels").textContent = c.width + "x" + c.height + " " + ink + " " + total;
}});
</script></body></html>
"""


def tether_bin() -> str:
    return os.environ.get("TETHER_BIN", str(ROOT / "target" / "release" / "tether"))


def chromium() -> str:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    pytest.fail("headless Chromium not found: install Debian's `chromium` (scripts/test.sh does)")


def browser(*args: str, timeout: int = 120) -> subprocess.CompletedProcess:
    with tempfile.TemporaryDirectory() as profile:
        return subprocess.run(
            [chromium(), *CHROME_FLAGS, f"--user-data-dir={profile}", *args],
            capture_output=True,
            text=True,
            timeout=timeout,
        )


def png_size(path: pathlib.Path) -> tuple[int, int]:
    b = path.read_bytes()
    assert b[:8] == b"\x89PNG\r\n\x1a\n", path
    assert b[12:16] == b"IHDR", path
    return struct.unpack(">II", b[16:24])


def dumped(dom: str, element_id: str) -> str:
    m = re.search(rf'<pre id="{element_id}">(.*?)</pre>', dom, re.S)
    assert m, f"no #{element_id} in the dumped DOM:\n{dom[-2000:]}"
    return html.unescape(m.group(1))


@pytest.fixture(scope="module")
def report(tmp_path_factory) -> pathlib.Path:
    tmp = tmp_path_factory.mktemp("report")
    out = tmp / "demo"
    spec = ROOT / "results" / "report" / "demo.toml"
    subprocess.run(
        [tether_bin(), "study", "run", str(spec), "--out", str(out), "--quiet"], check=True
    )
    page = subprocess.run(
        [tether_bin(), "study", "report", str(out)], check=True, capture_output=True, text=True
    ).stdout.strip()
    assert pathlib.Path(page) == out / "report" / "index.html"
    return out / "report"


def image_tags(page: str) -> list[tuple[str, int, int]]:
    return [
        (src, int(w), int(h))
        for src, w, h in re.findall(r'<img src="([^"]+)" width="(\d+)" height="(\d+)"', page)
    ]


def test_pngs_are_non_empty_with_the_size_the_page_gives(report):
    tags = image_tags((report / "index.html").read_text())
    assert len(tags) >= 5, tags
    for src, w, h in tags:
        f = report / src
        assert f.stat().st_size > 1000, f
        assert png_size(f) == (w, h), src


def test_every_image_loads_in_the_browser(report):
    page = (report / "index.html").read_text()
    assert "http://" not in page and "https://" not in page
    probe = report / "probe.html"
    probe.write_text(page.replace("</body>", IMG_PROBE + "</body>"))
    r = browser("--virtual-time-budget=10000", "--dump-dom", probe.as_uri())
    assert r.returncode == 0, r.stderr[-3000:]
    lines = dumped(r.stdout, "imgcheck").splitlines()
    tags = {src: (w, h) for src, w, h in image_tags(page)}
    assert len(lines) == len(tags), lines
    for line in lines:
        src, complete, size = line.split(" ")
        w, h = (int(v) for v in size.split("x"))
        assert complete == "true" and w > 0, f"broken image: {line}"
        assert (w, h) == tags[src], line
    assert int(dumped(r.stdout, "textlength")) > 500


def test_screenshot_is_not_blank(report, tmp_path):
    shot = tmp_path / "shot.png"
    r = browser(
        "--window-size=1280,2400",
        "--virtual-time-budget=10000",
        f"--screenshot={shot}",
        (report / "index.html").as_uri(),
    )
    assert r.returncode == 0, r.stderr[-3000:]
    assert png_size(shot) == (1280, 2400)
    probe = tmp_path / "pixels.html"
    probe.write_text(PIXEL_PROBE.format(data=base64.b64encode(shot.read_bytes()).decode()))
    r = browser("--virtual-time-budget=10000", "--dump-dom", probe.as_uri())
    assert r.returncode == 0, r.stderr[-3000:]
    size, ink, total = dumped(r.stdout, "pixels").split(" ")
    assert size == "1280x2400"
    # Figures, text and tables cover a good part of the first 2400 px; a blank page has none.
    assert int(ink) > 0.05 * int(total), (ink, total)
