"""The ablation's bookkeeping (trussnb.evaluate.ablation): each configuration's Table 3
read from its own output root, the mean over cases and the cut against INV with none."""
import numpy as np
import xarray as xr

from trussnb.evaluate.ablation import CONFIGS, ablation_table, collect
from trussnb.io.paths import case_dir
from trussnb.io import conventions as cv
from trussnb.io.case import case_file

CONV = ["OPTME_INV", "proposed", "OPTME_MX"]


def _table3(folder, values):
    folder.mkdir(parents=True, exist_ok=True)
    ds = xr.Dataset({"error_std": ("conversion", np.asarray(values) * 1e-4,
                                   cv.attrs("m", "mean error std"))},
                    coords={"conversion": ("conversion", CONV, cv.attrs("1", "method"))})
    cv.write_dataset(ds, case_file(folder, "table3"))


def test_collect_and_table(tmp_path):
    cases = ["undamaged", "damage01"]
    vals = {"none": ([2.0, 1.9, 1.8], [3.0, 2.9, 2.6]), "all": ([1.5, 0.8, 0.6], [2.5, 1.0, 0.8])}
    for name, per_case in vals.items():
        for c, v in zip(cases, per_case):
            _table3(case_dir(c, "quick", "field", root=tmp_path / name), v)
    ds = collect(tmp_path, cases=cases, configs=["none", "all", "no lens"])
    assert ds.error_std.sel(config="no lens").isnull().all()       # never ran: missing
    path = tmp_path / "ablation.nc"
    cv.write_dataset(ds, path)
    t = ablation_table(path)
    assert t.loc["all", "proposed"] == 0.9 and t.loc["none", "OPTME_INV"] == 2.5
    # the cut: 1 - 0.9 / 2.5 = 64 %; MX 1 - 0.7 / 2.5 = 72 %
    assert t.loc["all", "proposed cut vs INV, none [%]"] == 64.0
    assert t.loc["all", "MX cut vs INV, none [%]"] == 72.0
    assert set(CONFIGS) >= {"none", "all", "no camera motion", "no rolling shutter", "no lens",
                            "no frame stamps", "no reference clock"}
