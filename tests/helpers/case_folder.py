"""A minimal case folder for stage tests on videos made in the tests."""
import xarray as xr

from trussnb.io import conventions as cv
from trussnb.io.case import case_file


def minimal_case(folder, points: dict, image_width: int):
    """Write the ``ga_refinement`` stage 03 reads: sensor ``points`` {label: (u, v)} [px]
    of a video ``image_width`` px wide, nodes numbered from 1."""
    a = lambda u: cv.attrs(u, "test")  # noqa: E731
    labels = list(points)
    cv.write_dataset(xr.Dataset(
        {"refined_uv": (("point", "axis"), [list(points[k]) for k in labels], a("px"))},
        coords={"point": ("point", labels, a("1")),
                "role": ("point", ["sensor"] * len(labels), a("1")),
                "node": ("point", list(range(1, len(labels) + 1)), a("1")),
                "axis": ("axis", ["u", "v"], a("1"))},
        attrs={"image_width": image_width}), case_file(folder, "ga_refinement"))
