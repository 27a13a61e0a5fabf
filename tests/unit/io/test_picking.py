"""The picking widget's model (issue 17, item 2): events to points, snapping to a
known sub-pixel corner and target centre, and the CSVs new-case reads."""
import numpy as np
import pytest
from scipy import ndimage

from trussnb.io.case import CaseError, read_points
from trussnb.io.picking import PickModel, snap_centroid, snap_corner


def _corner_image(cu, cv, size=(120, 160), blur=1.2):
    """A checkerboard corner at (cu, cv) [px], rendered 8× finer and box-averaged."""
    s = 8
    h, w = size
    yy, xx = np.mgrid[0:h * s, 0:w * s]
    x = (xx + 0.5) / s - 0.5
    y = (yy + 0.5) / s - 0.5
    fine = np.where((x < cu) ^ (y < cv), 40.0, 220.0)
    img = fine.reshape(h, s, w, s).mean(axis=(1, 3))
    return ndimage.gaussian_filter(img, blur)


def _disk_image(cu, cv, r=4.0, size=(120, 160)):
    s = 8
    h, w = size
    yy, xx = np.mgrid[0:h * s, 0:w * s]
    x = (xx + 0.5) / s - 0.5
    y = (yy + 0.5) / s - 0.5
    fine = np.where((x - cu) ** 2 + (y - cv) ** 2 < r * r, 230.0, 30.0)
    return fine.reshape(h, s, w, s).mean(axis=(1, 3))


@pytest.mark.parametrize("cu, cv", [(70.3, 55.7), (81.62, 60.25)])
def test_snap_corner_finds_a_sub_pixel_corner(cu, cv):
    img = _corner_image(cu, cv)
    u, v = snap_corner(img, cu + 2.4, cv - 1.8)
    assert np.hypot(u - cu, v - cv) < 0.1


@pytest.mark.parametrize("cu, cv", [(70.3, 55.7), (90.81, 40.45)])
def test_snap_centroid_finds_a_target_centre(cu, cv):
    img = _disk_image(cu, cv)
    u, v = snap_centroid(img, cu + 1.7, cv + 1.2)
    assert np.hypot(u - cu, v - cv) < 0.05


def test_clicks_drags_and_deletes():
    m = PickModel(_corner_image(70.3, 55.7), snap=None)
    a = m.click(10, 12)
    b = m.click(30, 40)
    assert (a.label, b.label) == ("C1", "C2") and (a.u, a.v) == (10, 12)
    m.press(30.5, 40.5)                     # on b: selects it
    m.drag(50, 60)
    m.release(50, 60)
    assert (b.u, b.v) == (50, 60) and len(m.points["control"]) == 2
    m.set_mode("measurement")
    c = m.click(11, 12)                     # another mode: a new point, not a selection
    assert c.label == "M1" and len(m.points["measurement"]) == 1
    m.delete()                              # the selected one
    assert m.points["measurement"] == []
    m.set_mode("control")
    m.set_label("C1", "BN03")
    with pytest.raises(ValueError, match="taken"):
        m.set_label("C2", "BN03")


def test_a_dragged_point_snaps_where_it_is_dropped():
    m = PickModel(_corner_image(70.3, 55.7), snap="corner")
    p = m.click(20, 20)                     # flat image there: no corner, kept
    assert (p.u, p.v) == (20, 20)
    m.press(20, 20)
    m.drag(72, 54)
    m.release(72, 54)
    assert np.hypot(p.u - 70.3, p.v - 55.7) < 0.1


def test_roi_by_drag_and_write(tmp_path):
    m = PickModel(np.zeros((100, 100)), snap=None)
    for k, (u, v) in enumerate([(10, 10), (20, 10), (30, 12), (10, 40), (20, 42), (30, 44)]):
        p = m.click(u, v)
        m.set_xyz(p.label, 0.1 * k, 0.2 * (k % 2), 0.05 * k)
    m.set_mode("fixed")
    m.click(90, 5)
    m.set_mode("roi")
    m.press(40, 40)
    m.drag(60, 55)                           # nothing selected: the rectangle grows
    r = m.release(60, 55)
    assert r.size == (20, 15) and (r.u, r.v) == (50, 47.5)
    m.set_mode("measurement")
    q = m.click(50, 50)
    with pytest.raises(CaseError, match="M1"):
        m.write(tmp_path)                    # M1 has no coordinates: nothing written
    assert not list(tmp_path.iterdir())
    m.set_xyz(q.label, 1.0, 0.0, 0.0)
    files = m.write(tmp_path)
    c = read_points(files["control"], require=("label", "u", "v", "X", "Y", "Z"))
    assert c.labels == [f"C{k}" for k in range(1, 7)]
    np.testing.assert_allclose(c.xyz[3], [0.3, 0.2, 0.15])
    assert read_points(files["fixed"]).labels == ["F1"]


def test_the_widget_forwards_figure_events_to_the_model(tmp_path):
    """PointPicker on ipympl's canvas: a press/release adds a point, a drag moves it,
    the fields set label and coordinates, save writes the CSV (no browser here;
    the browser test drives the same widget in JupyterLab)."""
    import matplotlib

    matplotlib.use("module://ipympl.backend_nbagg")
    from trussnb.widgets import PointPicker

    p = PointPicker(_corner_image(70.3, 55.7), out=tmp_path, snap="corner")

    class Ev:
        def __init__(self, x, y):
            self.xdata, self.ydata, self.inaxes = x, y, p.ax
    p._on_press(Ev(72, 54))
    p._on_release(Ev(72, 54))
    (pt,) = p.model.points["control"]
    assert np.hypot(pt.u - 70.3, pt.v - 55.7) < 0.1            # snapped to the corner
    p._on_press(Ev(pt.u, pt.v))
    p._on_move(Ev(20, 20))
    p._on_release(Ev(20, 20))
    assert (pt.u, pt.v) == (20, 20)                             # flat there: kept
    p.label.value = "BN03"
    for box, c in zip(p.xyz, (1.1811, 0.0, 0.0)):
        box.value = c
    p._apply()
    p.mode.value = "fixed"
    p._on_press(Ev(100, 10))
    p._on_release(Ev(100, 10))
    p._save()
    assert "saved" in p.message.value
    c = read_points(tmp_path / "control_points.csv", require=("label", "X"))
    assert c.labels == ["BN03"] and c.xyz[0, 0] == 1.1811
    assert read_points(tmp_path / "fixed_points.csv").labels == ["F1"]
