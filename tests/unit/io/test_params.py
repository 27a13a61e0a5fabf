"""Parameter files: every case loads; bad input names file, key and rule."""
import shutil

import pytest

from trussnb.io.params import CASES, ParamsError, load_params
from trussnb.io.paths import PARAMS_DIR

# the paper's Table 1, typed again (member index, reduction)
TABLE1 = {"undamaged": (0, 0.0), "damage01": (3, 0.527), "damage02": (18, 0.527),
          "damage03": (6, 0.425), "damage04": (16, 0.725), "damage05": (11, 0.600),
          "damage06": (20, 0.88), "damage07": (5, 0.67), "damage08": (9, 0.48),
          "damage09": (2, 0.565), "damage10": (12, 0.62)}


@pytest.mark.parametrize("case", CASES)
def test_cases_match_table1_and_profiles_differ(case):
    q, f = load_params(case, "quick"), load_params(case, "full")
    assert (f["damage.member"], f["damage.reduction"]) == TABLE1[case]
    assert (f["video.width"], f["video.height"]) == (1920, 1080)
    assert f["video.duration_s"] * f["video.fps"] >= 1440
    assert q["video.width"] < 1000


def test_cameras_all_different():
    poses = {tuple(load_params(c).section("camera").items()) for c in CASES}
    assert len(poses) == 11


@pytest.fixture
def pdir(tmp_path):
    d = tmp_path / "params"
    shutil.copytree(PARAMS_DIR, d)
    return d


def _edit(path, old, new):
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new, 1))


def test_unknown_key_names_file_and_key(pdir):
    f = pdir / "cases" / "damage01.yaml"
    _edit(f, "yaw_deg:", "yaw_degs:")
    with pytest.raises(ParamsError) as e:
        load_params("damage01", params_dir=pdir)
    msg = str(e.value)
    assert "damage01.yaml" in msg and "camera.yaw_degs" in msg and "yaw_deg" in msg


def test_wrong_type(pdir):
    _edit(pdir / "defaults.yaml", "substeps: 8", "substeps: eight")
    with pytest.raises(ParamsError, match=r"defaults.yaml.*excitation.substeps.*expected int"):
        load_params("undamaged", params_dir=pdir)


def test_out_of_range(pdir):
    _edit(pdir / "cases" / "damage04.yaml", "yaw_deg: -22.0", "yaw_deg: -40.0")
    with pytest.raises(ParamsError, match=r"damage04.yaml.*camera.yaw_deg.*-25.0 <="):
        load_params("damage04", params_dir=pdir)


def test_profile_section_is_validated_too(pdir):
    _edit(pdir / "defaults.yaml", "    width: 640", "    widht: 640")
    with pytest.raises(ParamsError, match=r"\[quick\].*video.widht"):
        load_params("undamaged", "quick", params_dir=pdir)


def test_missing_key_and_unknown_case_and_profile(pdir):
    _edit(pdir / "defaults.yaml", "  noise_sigma: 1.5\n", "")
    with pytest.raises(ParamsError, match="missing keys video.noise_sigma"):
        load_params("undamaged", params_dir=pdir)
    with pytest.raises(ParamsError, match="no such case"):
        load_params("damage11")
    with pytest.raises(ParamsError, match="profile"):
        load_params("undamaged", "medium")


def test_profile_overrides_in_case_file(pdir):
    with (pdir / "cases" / "damage02.yaml").open("a") as fh:
        fh.write("quick:\n  video:\n    width: 320\n")
    assert load_params("damage02", "quick", params_dir=pdir)["video.width"] == 320
    assert load_params("damage02", "full", params_dir=pdir)["video.width"] == 1920


@pytest.mark.parametrize("value, ok", [(0, True), (5, False), (9, False), (10, True)])
def test_a_bootstrap_of_one_to_nine_records_is_refused_where_it_is_read(pdir, value, ok):
    """modal.bootstrap: 0 (none) or at least 10 records, as the bootstrap itself needs;
    1-9 are refused when the parameters are read, not deep in stage 05."""
    import re

    text = (pdir / "defaults.yaml").read_text()
    (pdir / "defaults.yaml").write_text(re.sub(r"(?m)^(  bootstrap:) *\d+", rf"\g<1> {value}",
                                               text, count=1))
    if ok:
        load_params("undamaged", params_dir=pdir)
    else:
        with pytest.raises(ParamsError, match=r"modal.bootstrap.*0 or 10 <= int value"):
            load_params("undamaged", params_dir=pdir)
