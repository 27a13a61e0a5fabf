"""The picking notebook in a real browser (issue 17, item 3).

Headless Chromium (the Debian packages ``chromium`` and ``chromium-driver``,
which ``.ci/run`` installs as root), driven by Selenium with the system driver
(nothing downloaded at run time), opens ``notebooks/pick_points`` in a running
JupyterLab, runs it, clicks six targets on the frame (snapping off, the fixed
zoom of the figure as drawn), saves, and the CSV is checked against the targets'
image positions (±1 image px). The screenshot is kept in the test's folder
(and copied to ``$TRUSSNB_BROWSER_SHOT`` when set). Without the browser the
test fails and says why; it does not skip.
"""
import io
import json
import os
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from trussnb.io.paths import NOTEBOOKS_DIR

CHROMIUM, DRIVER = "/usr/bin/chromium", "/usr/bin/chromedriver"
TARGETS = [(80, 60), (300, 90), (560, 70), (120, 280), (330, 250), (540, 300)]


def _need_browser():
    missing = [p for p in (CHROMIUM, DRIVER) if not Path(p).exists()]
    try:
        import selenium  # noqa: F401
    except ImportError:
        missing.append("the selenium package (requirements.txt)")
    if missing:
        pytest.fail(f"the browser test needs {', '.join(missing)}: install the Debian packages "
                    f"chromium and chromium-driver (as root: apt-get install chromium "
                    f"chromium-driver; .ci/run does) — not skipped", pytrace=False)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture()
def lab(tmp_path):
    """A JupyterLab on tmp_path with the picking notebook prepared for a frame with six
    bright targets at known pixels."""
    import cv2
    import jupytext
    import papermill as pm

    from trussnb.io.video import VideoWriter

    _need_browser()
    img = np.full((360, 640), 60, np.uint8)
    for u, v in TARGETS:
        cv2.circle(img, (u, v), 6, 255, -1)          # a disk centred on the pixel (u, v)
    with VideoWriter(tmp_path / "frame.mp4", 30.0, (640, 360), codec="mp4v") as vw:
        for _ in range(3):
            vw.write(img)
    jupytext.write(jupytext.read(NOTEBOOKS_DIR / "pick_points.py"), tmp_path / "src.ipynb")
    pm.execute_notebook(str(tmp_path / "src.ipynb"), str(tmp_path / "pick.ipynb"),
                        parameters={"video": str(tmp_path / "frame.mp4"),
                                    "out": str(tmp_path / "picked"), "snap": "off"},
                        prepare_only=True)
    nb = json.loads((tmp_path / "pick.ipynb").read_text())
    nb["metadata"].pop("jupytext", None)       # a plain notebook, not a jupytext pair
    (tmp_path / "pick.ipynb").write_text(json.dumps(nb))
    port, token = _free_port(), "trussnb-browser-test"
    jupyter = Path(sys.executable).with_name("jupyter")
    log = open(tmp_path / "lab.log", "w")
    proc = subprocess.Popen([str(jupyter), "lab", "--no-browser", "--allow-root",
                             f"--port={port}", f"--IdentityProvider.token={token}",
                             f"--ServerApp.root_dir={tmp_path}"],
                            stdout=log, stderr=subprocess.STDOUT, cwd=tmp_path)
    try:
        for _ in range(120):
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                time.sleep(0.5)
        else:
            pytest.fail(f"JupyterLab did not start: {(tmp_path / 'lab.log').read_text()[-2000:]}")
        yield f"http://127.0.0.1:{port}/lab/tree/pick.ipynb?token={token}", tmp_path
    finally:
        proc.terminate()
        try:
            proc.wait(20)
        except subprocess.TimeoutExpired:
            proc.kill()
        log.close()


def test_six_clicks_in_jupyterlab_give_the_pixels_under_them(lab):
    from PIL import Image
    from scipy import ndimage
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support import expected_conditions as EC
    from selenium.webdriver.support.ui import WebDriverWait

    url, folder = lab
    os.environ["SE_OFFLINE"] = "true"                 # no driver download, ever
    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--window-size=1400,1200",
              "--force-device-scale-factor=1"):
        opts.add_argument(a)
    d = webdriver.Chrome(service=Service(DRIVER), options=opts)
    try:
        wait = WebDriverWait(d, 120)
        d.get(url)
        wait.until(EC.presence_of_element_located((By.CSS_SELECTOR, ".jp-Notebook .jp-Cell")))
        time.sleep(3)
        d.find_element(By.XPATH, "//div[contains(@class,'lm-MenuBar-itemLabel') and "
                                 "text()='Run']").click()
        time.sleep(0.5)
        d.find_element(By.XPATH, "//div[contains(@class,'lm-Menu-itemLabel') and "
                                 "text()='Run All Cells']").click()
        fig = wait.until(EC.presence_of_element_located(
            (By.CSS_SELECTOR, ".jupyter-matplotlib-figure canvas")))
        time.sleep(4)
        d.execute_script("arguments[0].scrollIntoView({block: 'center'});", fig)
        time.sleep(1)
        canvas = d.find_elements(By.CSS_SELECTOR, ".jupyter-matplotlib-figure canvas")[-1]
        # where the targets are on the screen, from the canvas as drawn
        shot = np.asarray(Image.open(io.BytesIO(canvas.screenshot_as_png)).convert("L"), float)
        lab_, n = ndimage.label(shot > 200)
        sizes = ndimage.sum(shot > 200, lab_, range(1, n + 1))
        centres = ndimage.center_of_mass(shot > 200, lab_, range(1, n + 1))
        blobs = [c for s, c in zip(sizes, centres) if 20 < s < 2000]   # not the white margin
        assert len(blobs) == 6, f"{len(blobs)} targets seen on the canvas"
        d.find_element(By.XPATH, "//button[normalize-space()='fixed']").click()
        time.sleep(0.5)
        w, h = canvas.size["width"], canvas.size["height"]
        # the screen → image map, from the targets (their centres: a pixel's centre is
        # its index + 0.5 on the screen); the image pixel under each (integer) click
        screen = np.array([[c + 0.5, r + 0.5] for r, c in blobs])
        image = np.array(TARGETS, float)
        # targets and blobs pair by their order along the image's diagonal, both ways
        key = lambda xy: xy[0] + 1.37 * xy[1]                          # noqa: E731
        screen = screen[np.argsort([key(p) for p in screen])]
        image = image[np.argsort([key(p) for p in image])]
        A = np.c_[screen, np.ones(6)]
        coef = np.linalg.lstsq(A, image, rcond=None)[0]
        assert np.abs(A @ coef - image).max() < 0.5, "the figure shows the frame unevenly"
        clicks = np.round(screen)
        expected = np.c_[clicks, np.ones(6)] @ coef
        for x, y in clicks:
            ActionChains(d).move_to_element_with_offset(canvas, int(x - w / 2),
                                                        int(y - h / 2)).click().perform()
            time.sleep(0.4)
        d.find_element(By.XPATH, "//button[normalize-space()='save']").click()
        for _ in range(40):
            if (folder / "picked" / "fixed_points.csv").exists():
                break
            time.sleep(0.25)
        time.sleep(0.5)
        d.save_screenshot(str(folder / "browser.png"))
    finally:
        d.quit()
    if os.environ.get("TRUSSNB_BROWSER_SHOT"):
        shutil.copy(folder / "browser.png", os.environ["TRUSSNB_BROWSER_SHOT"])
    rows = (folder / "picked" / "fixed_points.csv").read_text().split()[1:]
    got = np.array([[float(x) for x in r.split(",")[1:3]] for r in rows])
    assert len(got) == 6
    for e in expected:                      # the image pixel under each click, ±1 px
        err = np.hypot(*(got - e).T).min()
        assert err <= 1.0, (e, got)
