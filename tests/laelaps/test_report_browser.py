"""The run page as a person sees it: report.html rendered by a real headless browser.

Chromium (Debian's package ``chromium``) loads the page from disk with the network off;
a copy of the page with a small script counts the images that decoded (naturalWidth > 0)
once everything has loaded, and the browser's DOM dump shows the count. Skipped with a
message where no Chromium is installed (``.ci/run`` installs it where it can).
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from laelaps.cli import main

ROOT = Path(__file__).resolve().parents[2]
BROWSER = shutil.which("chromium") or shutil.which("chromium-browser")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--hide-scrollbars"]
COUNT = """<script>window.addEventListener("load", () => {
  const imgs = [...document.images];
  const ok = imgs.filter(i => i.complete && i.naturalWidth > 0).length;
  const d = document.createElement("div"); d.id = "decoded";
  d.textContent = `decoded ${ok} of ${imgs.length}`; document.body.appendChild(d);
});</script>"""

pytestmark = pytest.mark.skipif(BROWSER is None, reason="no Chromium installed "
                                "(apt-get install chromium) to render the page")


def browser(tmp_path: Path, *args: str) -> str:
    profile = tmp_path / "profile"
    done = subprocess.run([BROWSER, *FLAGS, f"--user-data-dir={profile}", *args],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout


def test_the_run_page_loads_and_shows_every_figure(tmp_path, capsys):
    assert main(["run", str(ROOT / "scenarios" / "controller_servo.toml"), "--stop-time",
                 "0.3", "--no-progress", "--out", str(tmp_path / "runs")]) == 0
    folder = Path(capsys.readouterr().out.strip().splitlines()[-1])
    page = (folder / "report.html").read_text()
    probe = folder / "probe.html"
    probe.write_text(page.replace("</body>", COUNT + "</body>"))
    dom = browser(tmp_path, "--virtual-time-budget=5000", "--dump-dom", probe.as_uri())
    found = re.search(r"decoded (\d+) of (\d+)", dom)
    assert found, dom[-1000:]
    decoded, images = map(int, found.groups())
    assert images >= 4 and decoded == images          # every figure shows
    assert "controller_servo" in dom and "realtime_factor" in dom.replace(" ", "_")
    shot = tmp_path / "page.png"
    browser(tmp_path, "--window-size=1000,1400", f"--screenshot={shot}",
            (folder / "report.html").as_uri())
    import matplotlib.image

    pixels = matplotlib.image.imread(shot)
    assert pixels.shape[:2] == (1400, 1000) and float(np.std(pixels)) > 0.05  # not blank
