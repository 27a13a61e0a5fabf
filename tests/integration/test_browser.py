"""JupyterLab in a real browser: the picking notebook, opening an
executed notebook, saving a stage notebook.

Headless Chromium (the Debian packages ``chromium`` and ``chromium-driver``,
which ``./run.sh test`` installs as root), driven by Selenium with the system driver
(nothing downloaded at run time), against one JupyterLab for the module:

* the picking notebook: opened, run, six targets clicked on the frame (snapping
  off, the fixed zoom of the figure as drawn), saved, and the CSV checked against
  the targets' image positions (±1 image px). The screenshot is kept in the
  test's folder (and copied to ``$TRUSSNB_BROWSER_SHOT`` when set);
* an executed report, as the batch saves it, opens without "File Load Error"
  and shows its cells and outputs (a copy still paired with its ``.py`` does not);
* Ctrl+S on a stage notebook rewrites its header and leaves the batch's code
  fingerprint as it was.

Without the browser the tests fail and say why; they do not skip.
"""
import io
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

pytestmark = pytest.mark.slow   # a JupyterLab and a headless Chromium for the module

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
                    f"chromium-driver; ./run.sh test does) — not skipped", pytrace=False)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Lab:
    """A running JupyterLab serving ``folder``: :meth:`url` of a file in a workspace of
    its own (so that no tab of another test is restored)."""

    def __init__(self, port: int, token: str, folder: Path):
        self.port, self.token, self.folder = port, token, folder

    def url(self, path: str, workspace: str) -> str:
        return (f"http://127.0.0.1:{self.port}/lab/workspaces/{workspace}/tree/{path}"
                f"?reset&token={self.token}")


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    """A JupyterLab (one for the module) on a folder holding the picking notebook
    prepared for a frame with six bright targets at known pixels, an executed
    ``07_report`` made by the batch's own path, a control copy of it still paired
    with its ``.py``, and a copy of the package and the notebooks' sources."""
    import cv2
    import nbformat
    import papermill as pm

    from trussnb.io.paths import PROJ_ROOT
    from trussnb.run.batch import NotebookTask, read_notebook, run_notebook
    from trussnb.io.video import VideoWriter

    _need_browser()
    tmp_path = tmp_path_factory.mktemp("lab")
    img = np.full((360, 640), 60, np.uint8)
    for u, v in TARGETS:
        cv2.circle(img, (u, v), 6, 255, -1)          # a disk centred on the pixel (u, v)
    with VideoWriter(tmp_path / "frame.mp4", 30.0, (640, 360), codec="mp4v") as vw:
        for _ in range(3):
            vw.write(img)
    nbformat.write(read_notebook("pick_points"), tmp_path / "src.ipynb")  # the batch's conversion
    pm.execute_notebook(str(tmp_path / "src.ipynb"), str(tmp_path / "pick.ipynb"),
                        parameters={"video": str(tmp_path / "frame.mp4"),
                                    "out": str(tmp_path / "picked"), "snap": "off"},
                        prepare_only=True)
    # the report as the batch runs and saves it (no case has results: it stops, saying so)
    rep = run_notebook(NotebookTask(None, "07_report",
                                    {"profile": "quick", "world": "paper", "cases": [],
                                     "by_hand": [], "left_out": {}},
                                    str(tmp_path / "outputs" / "07_report.quick.ipynb")))
    paired = nbformat.read(tmp_path / "outputs" / "07_report.quick.ipynb", as_version=4)
    paired.metadata["jupytext"] = {"formats": "py:percent"}  # as executed copies were
    nbformat.write(paired, tmp_path / "outputs" / "paired.ipynb")
    shutil.copytree(PROJ_ROOT / "trussnb", tmp_path / "project" / "trussnb",
                    ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(NOTEBOOKS_DIR, tmp_path / "project" / "notebooks")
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
        server = Lab(port, token, tmp_path)
        server.report = rep
        yield server
    finally:
        proc.terminate()
        try:
            proc.wait(20)
        except subprocess.TimeoutExpired:
            proc.kill()
        log.close()


@pytest.fixture(scope="module")
def browser(lab):
    """Headless Chromium (the system's, with its driver; nothing downloaded)."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    os.environ["SE_OFFLINE"] = "true"                 # no driver download, ever
    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--window-size=1400,1200",
              "--force-device-scale-factor=1"):
        opts.add_argument(a)
    d = webdriver.Chrome(service=Service(DRIVER), options=opts)
    try:
        yield d
    finally:
        d.quit()


def test_six_clicks_in_jupyterlab_give_the_pixels_under_them(lab, browser):
    from PIL import Image
    from scipy import ndimage
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support import expected_conditions as EC
    from selenium.webdriver.support.ui import WebDriverWait

    url, folder = lab.url("pick.ipynb", "pick"), lab.folder
    d = browser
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
    finally:
        d.save_screenshot(str(folder / "browser.png"))
    if os.environ.get("TRUSSNB_BROWSER_SHOT"):
        shutil.copy(folder / "browser.png", os.environ["TRUSSNB_BROWSER_SHOT"])
    rows = (folder / "picked" / "fixed_points.csv").read_text().split()[1:]
    got = np.array([[float(x) for x in r.split(",")[1:3]] for r in rows])
    assert len(got) == 6
    for e in expected:                      # the image pixel under each click, ±1 px
        err = np.hypot(*(got - e).T).min()
        assert err <= 1.0, (e, got)


def _open(d, url: str, timeout: float = 90.0):
    """Load ``url`` and wait until a notebook's cells or a dialog are shown; returns the
    texts of the dialogs and the notebook's rendered text."""
    from selenium.webdriver.common.by import By

    d.get(url)
    t0 = time.time()
    while time.time() - t0 < timeout:
        dialogs = d.find_elements(By.CSS_SELECTOR, ".jp-Dialog")
        cells = d.find_elements(By.CSS_SELECTOR, ".jp-NotebookPanel .jp-Cell")
        if dialogs or len(cells) > 3:
            break
        time.sleep(0.25)
    time.sleep(1.5)                      # late dialogs and the rest of the cells
    return ([e.text for e in d.find_elements(By.CSS_SELECTOR, ".jp-Dialog")],
            " ".join(e.text for e in d.find_elements(By.CSS_SELECTOR, ".jp-NotebookPanel")))


def test_an_executed_notebook_opens_in_jupyterlab(lab, browser):
    """The executed report, saved by the batch's own path (:func:`run_notebook`), opens
    in JupyterLab: no "File Load Error", its cells and its outputs render. A copy that
    keeps the source's jupytext pairing does show the error (the check can fail)."""
    rep = lab.report
    assert not rep.ok and rep.error.startswith("RuntimeError: no case has complete"), rep
    dialogs, text = _open(browser, lab.url("outputs/paired.ipynb", "paired"))
    assert any("File Load Error" in s for s in dialogs), dialogs
    dialogs, text = _open(browser, lab.url("outputs/07_report.quick.ipynb", "report"))
    browser.save_screenshot(str(lab.folder / "report.png"))
    assert not dialogs, dialogs
    assert "07 — Report: every case together" in text              # a markdown cell
    assert "check_notebook_parameters(globals()" in text            # a code cell
    assert "no case has complete, current results" in text          # its executed output


def test_a_save_in_jupyterlab_leaves_the_batch_up_to_date(lab, browser, monkeypatch):
    """Ctrl+S on a stage notebook opened as a notebook: jupytext rewrites the source's
    header (jupytext_version, format_version, the kernel's display_name), and the
    batch's code fingerprint stays the same. On a copy of the package and the
    notebooks, so the project's own sources are never written."""
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    import trussnb.run.batch as b

    project = lab.folder / "project"
    monkeypatch.setattr(b, "PROJ_ROOT", project)
    monkeypatch.setattr(b, "NOTEBOOKS_DIR", project / "notebooks")
    src = project / "notebooks" / "03_tracking.py"
    before_text, before = src.read_text(), b.code_fingerprint()
    d = browser
    try:
        d.get(lab.url("project/notebooks", "save"))
        item = None
        for _ in range(120):
            items = [e for e in d.find_elements(By.CSS_SELECTOR, ".jp-DirListing-item")
                     if e.text.split("\n")[0] == "03_tracking.py"]
            if items:
                item = items[0]
                break
            time.sleep(0.25)
        assert item is not None, "the file browser does not list 03_tracking.py"
        ActionChains(d).context_click(item).perform()
        time.sleep(0.5)
        menu = [e for e in d.find_elements(By.CSS_SELECTOR, ".lm-Menu-itemLabel")
                if e.text == "Open With"]
        ActionChains(d).move_to_element(menu[0]).perform()
        time.sleep(0.8)
        [e for e in d.find_elements(By.CSS_SELECTOR, ".lm-Menu-itemLabel")
         if e.text == "Notebook"][0].click()
        for _ in range(120):
            if len(d.find_elements(By.CSS_SELECTOR, ".jp-NotebookPanel .jp-Cell")) > 3:
                break
            time.sleep(0.25)
        time.sleep(2)
        d.find_elements(By.CSS_SELECTOR, ".jp-NotebookPanel .jp-Cell")[0].click()
        ActionChains(d).key_down(Keys.CONTROL).send_keys("s").key_up(Keys.CONTROL).perform()
        for _ in range(80):
            if src.read_text() != before_text:
                break
            time.sleep(0.25)
        time.sleep(1)
    finally:
        d.save_screenshot(str(lab.folder / "save.png"))
    after_text = src.read_text()
    assert after_text != before_text, "JupyterLab did not save the notebook"
    assert "jupytext_version:" in after_text                          # the header rewritten
    assert b.code_fingerprint() == before
