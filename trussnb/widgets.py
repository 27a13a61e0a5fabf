"""JupyterLab widgets: point picking on a video frame.

:class:`PointPicker` draws a :class:`trussnb.io.picking.PickModel` in an
interactive matplotlib figure (ipympl: ``%matplotlib widget``) with
ipywidgets controls, and forwards the figure's mouse events to the model:

* the figure's toolbar zooms and pans (clicks then do not pick);
* the contrast slider sets the grey levels shown;
* a click adds a point of the chosen mode (control, measurement, fixed, roi),
  snapped as the snapping choice says; a press on a point and a drag moves
  it; an ROI is a press-drag-release rectangle;
* the label and X, Y, Z fields edit the selected point, *delete* removes it;
* *save* writes the CSVs that ``python -m trussnb new-case`` reads.

Everything the picker does is the model's (tested without a browser,
``tests/unit/io/test_picking.py``); the browser test (``tests/integration/test_browser.py``) drives
this widget in a running JupyterLab.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from trussnb.io.picking import MODES, PickModel

__all__ = ["PointPicker"]

_COLOURS = {"control": "#00bcd4", "measurement": "#ffb300", "fixed": "#e53935",
            "roi": "#8bc34a"}


class PointPicker:
    """Pick control, measurement and fixed points (and ROIs) on a frame.

    Parameters
    ----------
    frame : ndarray, shape (h, w) or (h, w, 3)
        The frame.
    out : path, optional
        Where *save* writes the CSVs (default: the working folder).
    snap : {"corner", "centroid", None}, optional
        Initial snapping.
    """

    def __init__(self, frame: np.ndarray, *, out: str | Path = ".", snap: str | None = "corner"):
        import ipywidgets as w
        import matplotlib.pyplot as plt

        self.model = PickModel(np.asarray(frame), snap=snap)
        self.out = Path(out)
        g = np.asarray(frame, float)
        g = g.mean(axis=2) if g.ndim == 3 else g
        self._gray = g
        with plt.ioff():
            self.fig, self.ax = plt.subplots(figsize=(9, 9 * g.shape[0] / g.shape[1]))
        self._img = self.ax.imshow(g, cmap="gray", vmin=float(g.min()), vmax=float(g.max()),
                                   interpolation="nearest")
        self.ax.set_axis_off()
        self.fig.tight_layout()
        self._artists: list = []
        self.mode = w.ToggleButtons(options=list(MODES), value="control", description="mode")
        self.snap = w.Dropdown(options=[("corner", "corner"), ("target centroid", "centroid"),
                                        ("off", "off")], value=snap or "off", description="snap")
        lo, hi = float(g.min()), float(g.max())
        self.contrast = w.FloatRangeSlider(value=(lo, hi), min=lo, max=hi, step=(hi - lo) / 255
                                           or 1.0, description="contrast")
        self.label = w.Text(description="label")
        self.xyz = [w.FloatText(description=c, layout=w.Layout(width="160px")) for c in "XYZ"]
        self.apply = w.Button(description="apply")
        self.delete = w.Button(description="delete", button_style="warning")
        self.save = w.Button(description="save", button_style="success")
        self.message = w.HTML()
        self.mode.observe(lambda ch: self._set_mode(ch["new"]), "value")
        self.snap.observe(lambda ch: setattr(self.model, "snap",
                                             None if ch["new"] == "off" else ch["new"]), "value")
        self.contrast.observe(lambda ch: self._set_contrast(*ch["new"]), "value")
        self.apply.on_click(lambda _: self._apply())
        self.delete.on_click(lambda _: self._delete())
        self.save.on_click(lambda _: self._save())
        c = self.fig.canvas
        c.mpl_connect("button_press_event", self._on_press)
        c.mpl_connect("motion_notify_event", self._on_move)
        c.mpl_connect("button_release_event", self._on_release)
        self._down = False
        # ipympl's canvas is a widget; under another backend the figure goes in an Output
        view = c if isinstance(c, w.DOMWidget) else w.Output()
        if not isinstance(c, w.DOMWidget):
            with view:
                from IPython.display import display

                display(self.fig)
        self.widget = w.VBox([w.HBox([self.mode, self.snap]), self.contrast, view,
                              w.HBox([self.label, *self.xyz, self.apply, self.delete]),
                              w.HBox([self.save, self.message])])

    @classmethod
    def from_video(cls, video, index: int = 0, **kw) -> "PointPicker":
        """A picker on frame ``index`` (default the first) of a video.

        Parameters
        ----------
        video : path-like
            The video file.
        index : int, optional
            The frame.
        **kw
            ``out`` and ``snap``, as for :class:`PointPicker`.

        Returns
        -------
        PointPicker
            The picker on that frame.
        """
        from trussnb.io.video import VideoReader

        with VideoReader(video) as v:
            frame = v.read(index)
        return cls(frame, **kw)

    # ----- events -------------------------------------------------------------
    def _picking(self, ev) -> bool:
        tb = getattr(self.fig.canvas, "toolbar", None)
        busy = tb is not None and str(getattr(tb, "mode", "")) not in ("", "None")
        return ev.inaxes is self.ax and ev.xdata is not None and not busy

    def _on_press(self, ev) -> None:
        if self._picking(ev):
            self._down = True
            self.model.press(ev.xdata, ev.ydata)

    def _on_move(self, ev) -> None:
        if self._down and self._picking(ev):
            self.model.drag(ev.xdata, ev.ydata)
            self.redraw()

    def _on_release(self, ev) -> None:
        if self._down and self._picking(ev):
            self.model.release(ev.xdata, ev.ydata)
        self._down = False
        self._show_selected()
        self.redraw()

    # ----- controls -----------------------------------------------------------
    def _set_mode(self, mode: str) -> None:
        self.model.set_mode(mode)
        self._show_selected()
        self.redraw()

    def _set_contrast(self, lo: float, hi: float) -> None:
        self._img.set_clim(lo, max(hi, lo + 1e-6))
        self.fig.canvas.draw_idle()

    def _show_selected(self) -> None:
        p = self.model.selected
        self.label.value = "" if p is None else p.label
        for box, c in zip(self.xyz, (p.xyz if p is not None and p.xyz else (0.0, 0.0, 0.0))):
            box.value = c

    def _apply(self) -> None:
        p = self.model.selected
        if p is None:
            self.message.value = "select a point first"
            return
        try:
            if self.label.value != p.label:
                self.model.set_label(p.label, self.label.value)
            if self.model.mode in ("control", "measurement"):
                self.model.set_xyz(p.label, *(b.value for b in self.xyz))
            self.message.value = f"{p.label}: ({p.u:.2f}, {p.v:.2f}) px"
        except ValueError as exc:
            self.message.value = f"<b>{exc}</b>"
        self.redraw()

    def _delete(self) -> None:
        self.model.delete()
        self._show_selected()
        self.redraw()

    def _save(self) -> None:
        from trussnb.io.case import CaseError

        try:
            files = self.model.write(self.out)
            self.message.value = "saved " + ", ".join(str(f) for f in files.values())
        except CaseError as exc:
            self.message.value = f"<b>{exc}</b>"

    # ----- drawing -------------------------------------------------------------
    def redraw(self) -> None:
        """Draw every point, the selected one larger."""
        from matplotlib.patches import Rectangle

        for a in self._artists:
            a.remove()
        self._artists = []
        for mode, pts in self.model.points.items():
            col = _COLOURS[mode]
            for p in pts:
                big = p is self.model.selected
                if p.size is not None:
                    r = Rectangle((p.u - p.size[0] / 2, p.v - p.size[1] / 2), *p.size,
                                  fill=False, ec=col, lw=2 if big else 1)
                    self._artists.append(self.ax.add_patch(r))
                else:
                    self._artists += self.ax.plot(p.u, p.v, "+", color=col,
                                                  ms=14 if big else 9, mew=2 if big else 1.2)
                self._artists.append(self.ax.annotate(p.label, (p.u, p.v), color=col,
                                                      xytext=(5, 5), textcoords="offset points",
                                                      fontsize=8))
        self.fig.canvas.draw_idle()

    def _ipython_display_(self):
        from IPython.display import display

        display(self.widget)
