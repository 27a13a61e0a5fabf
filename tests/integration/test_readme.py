"""Every command of the README, as a new user would type it (issue 14).

Each fenced ``bash`` block is preceded by ``<!-- readme: short -->`` or
``<!-- readme: long -->``. Short commands run exactly as written, in a copy
of the project (its ``.venv`` linked to this one), with the inputs a user
would bring made here (``my_video.mp4``, ``my_points.csv``). Long ones —
batches, the suite itself, JupyterLab, a cluster, benchmarks on full-profile
data — are checked without their work: the batch with ``--dry-run``, the
suite by collecting it, a program with ``--help``, a script by compiling it.
"""
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from trussnb.io.paths import PROJ_ROOT

README = PROJ_ROOT / "README.md"


def blocks():
    text = README.read_text()
    found = re.findall(r"<!-- readme: (short|long) -->\n```bash\n(.*?)```", text, re.S)
    assert len(found) == text.count("```bash"), "every bash block needs a readme marker"
    out = []
    for kind, body in found:
        body = body.replace("\\\n", " ")
        out.append((kind, [ln.split(" # ")[0].strip() for ln in body.splitlines()
                           if ln.strip() and not ln.lstrip().startswith("#")]))
    return out


def _dry(cmd: str) -> str | None:
    """The dry-run form of a long command (None: nothing to run)."""
    cmd = cmd.rstrip("& ").strip()
    words = shlex.split(cmd)
    if cmd.startswith("./run.sh main"):
        return cmd + " --dry-run"
    if cmd.startswith("./run.sh test"):
        return cmd + " --collect-only -q"
    if cmd.startswith("./run.sh lab"):
        return cmd + " --help"
    if words[0] == "dask":
        return f"{words[0]} {words[1]} --help"
    if words[0] == "bash":
        return f"bash -n {words[1]}"
    if words[0].endswith("python") and words[1:3] == ["-m", "trussnb"]:
        return f"{words[0]} -m trussnb {words[3]} --help"      # needs the user's files
    if words[0].endswith("python") and words[1].endswith(".py"):
        return f"{sys.executable} -m py_compile {words[1]}"
    raise AssertionError(f"no dry run known for a long README command: {cmd}")


@pytest.fixture(scope="module")
def copy(tmp_path_factory):
    root = tmp_path_factory.mktemp("readme") / "trussnb"
    files = subprocess.run(["git", "ls-files"], cwd=PROJ_ROOT, capture_output=True, text=True,
                           check=True).stdout.split()
    for f in files:
        if (PROJ_ROOT / f).is_file():
            (root / f).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(PROJ_ROOT / f, root / f)
    venv = Path(sys.executable).parent.parent
    # the copy's run.sh reinstalls into a venv whose stamp is stale, and its editable
    # install would then point at the copy (gone after the test): refuse that instead
    import hashlib

    want = hashlib.sha256((PROJ_ROOT / "requirements.txt").read_bytes()
                          + (PROJ_ROOT / "pyproject.toml").read_bytes()).hexdigest()
    stamp = venv / ".requirements.sha"
    if not stamp.exists() or stamp.read_text().strip() != want:
        pytest.fail(f"{venv} was not set up by ./run.sh for these requirements (its "
                    f".requirements.sha is stale): run ./run.sh test, which refreshes it",
                    pytrace=False)
    (root / ".venv").symlink_to(venv)
    # what a user brings for "Your own video": a short MP4 and two points on it
    from scipy import ndimage

    from trussnb.io.video import VideoWriter

    base = ndimage.gaussian_filter(np.random.default_rng(1).normal(128, 40, (360, 640)), 1.6)
    with VideoWriter(root / "my_video.mp4", 30.0, (640, 360), codec="mp4v") as vw:
        for k in range(30):
            vw.write(np.clip(ndimage.shift(base, (0.1 * k, 0)), 0, 255).astype(np.uint8))
    (root / "my_points.csv").write_text("label,u,v\nA,200,180\nB,440,180\n")
    return root


def _run(cmd: str, root: Path) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if not k.startswith("TRUSSNB_")}
    env["TRUSSNB_OUTPUTS"] = str(root / "outputs")   # the copy's own outputs/
    env["TRUSSNB_PROGRESS"] = "0"
    # the venv's bin first, as a user who typed `.venv/bin/...` gets those programs
    env["PATH"] = f"{Path(sys.executable).parent}:{env['PATH']}"
    return subprocess.run(cmd, shell=True, cwd=root, env=env, capture_output=True, text=True,
                          timeout=300)


def test_every_block_is_marked_and_the_lists_are_not_empty():
    kinds = [k for k, _ in blocks()]
    assert kinds.count("short") >= 3 and kinds.count("long") >= 3


@pytest.mark.slow
def test_short_readme_commands_run_as_written(copy):
    for kind, cmds in blocks():
        if kind != "short":
            continue
        for cmd in cmds:
            r = _run(cmd, copy)
            assert r.returncode == 0, f"{cmd}\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}"
    assert (copy / "my_tracks.nc").exists()
    assert (copy / "beam.nc").exists() and (copy / "beam_modes" / "modes.csv").exists()
    # the executed copy goes to /tmp (the batch's own in the case folder is left alone);
    # the notebook's datasets land in the case folder
    assert Path("/tmp/00_pbgm.undamaged.ipynb").exists()
    assert not (copy / "outputs" / "quick" / "undamaged" / "00_pbgm.undamaged.ipynb").exists()
    assert (copy / "outputs" / "quick" / "undamaged" / "truth.nc").exists()


@pytest.mark.slow
def test_long_readme_commands_pass_a_dry_run(copy):
    for kind, cmds in blocks():
        if kind != "long":
            continue
        for cmd in cmds:
            dry = _dry(cmd)
            r = _run(dry, copy)
            assert r.returncode == 0, f"{cmd} -> {dry}\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}"
            if "--dry-run" in dry:
                assert "nothing was run or written" in r.stdout
