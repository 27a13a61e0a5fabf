"""Every figure of the package (matplotlib; each returns its Figure).

One colour per source in every figure (:data:`SOURCE_COLOURS`): the truth
black, the camera blue, the digital twin green, the paper orange, the FE
model's exact values grey.
"""
from __future__ import annotations

import json

import matplotlib.pyplot as plt
import numpy as np
import xarray as xr
from matplotlib.ticker import MaxNLocator

from trussnb.model.structure import Truss

__all__ = ["plot_ablation", "plot_found_modes", "plot_truss", "plot_vertical_modes", "plot_frame_with_points",
           "plot_truth_midspan", "contact_sheet", "plot_refined_points", "plot_convergence",
           "plot_roi_features", "plot_member_masks", "plot_track_comparison", "plot_node_errors",
           "plot_psd_compare", "plot_mode_shapes", "plot_table3", "plot_correlation_heatmap",
           "plot_twin_comparison", "plot_record_convergence", "plot_realism", "plot_localisation",
           "plot_stabilisation", "SOURCE_COLOURS",
           "LEGEND_SIZE"]

#: The colour of each source of a number, the same in every figure.
SOURCE_COLOURS = {"truth": "k", "camera": "tab:blue", "twin": "tab:green",
                  "paper": "tab:orange", "fe": "0.45"}
#: Legend text size of every figure.
LEGEND_SIZE = 9



def _camera_shades(n: int) -> list:
    """``n`` blues, light to dark: several series that all come from the camera."""
    return [plt.get_cmap("Blues")(v) for v in np.linspace(0.45, 0.95, n)]


_KIND_STYLE = {
    "bottom_chord": ("tab:blue", 1.6), "top_chord": ("tab:blue", 1.6),
    "vertical": ("tab:green", 1.2), "end_post": ("tab:blue", 1.6),
    "diagonal": ("tab:olive", 1.2), "bottom_transverse": ("0.6", 0.8),
    "top_transverse": ("0.6", 0.8), "bottom_bracing": ("0.75", 0.6),
    "top_bracing": ("0.75", 0.6),
}


def _equal_axes(ax, xyz: np.ndarray, zoom: float = 1.0) -> None:
    lo, hi = xyz.min(0), xyz.max(0)
    ax.set_box_aspect(np.maximum(hi - lo, 0.15 * (hi - lo).max()), zoom=zoom)


def plot_truss(truss: Truss, *, node_numbers: bool = True, member_indices: bool = True,
               sensors: bool = True):
    """The truss: a 3-D overview and the near plane's elevation, annotated.

    The elevation (x–z, the camera's side) carries the node numbers of the
    near plane, the captured-region member indices 1–29 and sensors S1–S16;
    the 3-D view shows both planes, cross members and bracing, with the far
    plane's node numbers.

    Parameters
    ----------
    truss : Truss
        The truss (:func:`trussnb.model.structure.build_truss`).
    node_numbers, member_indices, sensors : bool, optional
        Annotate the node numbers, the captured members' indices, the sensors.

    Returns
    -------
    matplotlib.figure.Figure
        The figure (3-D view above, elevation below).
    """
    fig = plt.figure(figsize=(14, 7.5))
    gs = fig.add_gridspec(2, 1, height_ratios=(1.25, 1.0))
    ax3 = fig.add_subplot(gs[0], projection="3d")
    ax2 = fig.add_subplot(gs[1])
    xyz = truss.xyz
    for m in truss.members:
        a, b = xyz[m.i - 1], xyz[m.j - 1]
        color, lw = _KIND_STYLE[m.kind]
        if m.index:
            color, lw = "tab:red", 2.2
        ax3.plot(*np.c_[a, b], color=color, lw=lw)
        if m.plane == "near":
            ax2.plot([a[0], b[0]], [a[2], b[2]], color=color, lw=lw + 0.6, zorder=1)
            if member_indices and m.index:
                c = (a + b) / 2
                ax2.text(c[0], c[2], str(m.index), color="darkred", fontsize=8, ha="center",
                         va="center", zorder=4,
                         bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="darkred", lw=0.5))
    near = [k for k, lab in enumerate(truss.labels) if lab[1] == "N"]
    if node_numbers:
        for k in near:
            p = xyz[k]
            dz = 0.035 if truss.labels[k][0] == "T" else -0.05
            ax2.text(p[0], p[2] + dz, str(k + 1), fontsize=7, color="0.2", ha="center",
                     va="center")
        for k, lab in enumerate(truss.labels):
            if lab[1] == "F":
                ax3.text(*(xyz[k] + [0, 0, 0.03]), str(k + 1), fontsize=6, color="0.35",
                         ha="center")
    if sensors:
        s = truss.sensor_nodes - 1
        ax3.scatter(*xyz[s].T, s=30, c="gold", edgecolors="k", depthshade=False, zorder=5)
        ax2.scatter(xyz[s, 0], xyz[s, 2], s=60, c="gold", edgecolors="k", zorder=5,
                    label="sensor nodes")
        for k, n in enumerate(truss.sensor_nodes, start=1):
            p = xyz[n - 1]
            dz = 0.085 if k > 8 else -0.11
            ax2.text(p[0], p[2] + dz, f"S{k}", fontsize=8, color="k", ha="center",
                     va="center", weight="bold")
    ax2.plot([], [], color="tab:red", lw=2.2, label="captured members 1-29")
    ax2.set_aspect("equal")
    ax2.set_xlabel("x (span) [m]")
    ax2.set_ylabel("z (up) [m]")
    ax2.set_ylim(xyz[:, 2].min() - 0.18, xyz[:, 2].max() + 0.18)
    ax2.legend(loc="upper right", fontsize=8, ncol=2)
    ax2.set_title("Near plane (y = 0, the camera's side): node numbers, member indices, "
                  "sensors S1-S16")
    ax3.set_xlabel("x [m]")
    ax3.set_ylabel("y [m]")
    ax3.set_zlabel("z [m]")
    ax3.set_yticks([0, float(xyz[:, 1].max())])
    ax3.set_zticks([0, float(xyz[:, 2].max())])
    _equal_axes(ax3, xyz, zoom=1.35)
    ax3.view_init(elev=22, azim=-62)
    ax3.set_title("3-D view: both planes, cross members and bracing (far-plane node numbers)")
    fig.tight_layout()
    return fig


def plot_vertical_modes(truss: Truss, modes: xr.Dataset, *, n: int = 3, amplitude: float = 0.25):
    """Deformed shapes of the first ``n`` vertical bending modes (3-D).

    Parameters
    ----------
    truss : Truss
        The truss the modes are of.
    modes : xarray.Dataset
        A modal analysis (``shape``, ``frequency``, ``vertical_order``).
    n : int, optional
        Vertical modes drawn (at most those in ``modes``).
    amplitude : float, optional
        Largest translation drawn, as a fraction of the bay height (0.4 m).

    Returns
    -------
    matplotlib.figure.Figure
        One 3-D panel per mode, the undeformed truss in grey.
    """
    vert = modes.where(modes.vertical_order > 0, drop=True)
    n = min(n, vert.sizes["mode"])
    fig = plt.figure(figsize=(5.2 * n, 4.2))
    for k in range(n):
        ax = fig.add_subplot(1, n, k + 1, projection="3d")
        u = vert.shape.isel(mode=k).sel(dof=["ux", "uy", "uz"]).values
        scale = amplitude * 0.4 / np.abs(u).max()
        d = truss.xyz + scale * u
        for m in truss.members:
            ax.plot(*truss.xyz[[m.i - 1, m.j - 1]].T, color="0.8", lw=0.6)
            ax.plot(*d[[m.i - 1, m.j - 1]].T, color="tab:blue", lw=1.1)
        f = float(vert.frequency.isel(mode=k))
        ax.set_title(f"vertical mode {k + 1}: {f:.3f} Hz")
        _equal_axes(ax, d)
        ax.view_init(elev=12, azim=-75)
        ax.set_axis_off()
    fig.tight_layout()
    return fig


def plot_frame_with_points(frame: np.ndarray, *, sensors=None, picked=None, title: str = ""):
    """A video frame with the sensor points and the picked calibration points.

    Parameters
    ----------
    frame : ndarray, shape (h, w)
        The frame (grey levels 0-255).
    sensors, picked : tuple, optional
        (labels, uv) pairs, uv of shape (n, 2) as (u, v) [px].
    title : str, optional
        The axes' title.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    h, w = frame.shape[:2]
    fig, ax = plt.subplots(figsize=(12, 12 * h / w + 0.6))
    ax.imshow(frame, cmap="gray", vmin=0, vmax=255)
    if picked is not None:
        labels, uv = picked
        ax.scatter(uv[:, 0], uv[:, 1], s=70, facecolors="none", edgecolors="cyan", lw=1.5,
                   label="picked calibration points")
        for lab, p in zip(labels, uv):
            ax.annotate(lab, p, xytext=(5, -7), textcoords="offset points", color="cyan",
                        fontsize=7)
    if sensors is not None:
        labels, uv = sensors
        ax.scatter(uv[:, 0], uv[:, 1], s=25, c="gold", marker="x", label="sensor points")
        for lab, p in zip(labels, uv):
            ax.annotate(lab, p, xytext=(4, 8), textcoords="offset points", color="gold",
                        fontsize=7)
    ax.set_xlabel("u [px]")
    ax.set_ylabel("v [px]")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title)
    fig.tight_layout()
    return fig


def plot_truth_midspan(truth: xr.Dataset, node: int, *, nperseg: int, fe_frequencies=None):
    """Time history and PSD of one node's true displacement, FE frequencies marked.

    Parameters
    ----------
    truth : xarray.Dataset
        The truth (``displacement`` (time, node, component) [m], uniform ``time``).
    node : int
        The node's number.
    fe_frequencies : sequence of float, optional
        Frequencies [Hz] marked as V1, V2, … on the spectrum.
    nperseg : int
        Welch segment length [samples] (a case's ``modal.nperseg``; at most the
        record's).

    Returns
    -------
    matplotlib.figure.Figure
        The x, y, z histories [mm] and the y, z spectra [m²/Hz].
    """
    from scipy.signal import welch

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(13, 3.8))
    d = truth.displacement.sel(node=node)
    t = truth.time.values
    # all of it is the truth: its colour, the components told apart by shade and style
    styles = {"z": ("k", "-"), "y": ("0.45", "-"), "x": ("0.65", ":")}
    for comp, (color, ls) in styles.items():
        a1.plot(t, 1e3 * d.sel(component=comp).values, lw=0.8, color=color, ls=ls,
                label=f"truth, {comp}")
    a1.set_xlabel("time [s]")
    a1.set_ylabel("displacement [mm]")
    a1.set_title(f"true displacement of node {node}")
    a1.legend(ncol=3, fontsize=LEGEND_SIZE, loc="upper right")
    fs = 1.0 / float(t[1] - t[0])
    for comp in ("z", "y"):
        color, ls = styles[comp]
        f, p = welch(d.sel(component=comp).values, fs=fs, nperseg=min(nperseg, len(t)))
        a2.semilogy(f, p, color=color, ls=ls, label=f"truth, {comp}")
    if fe_frequencies is not None:
        for k, fr in enumerate(fe_frequencies, start=1):
            a2.axvline(fr, color=SOURCE_COLOURS["fe"], ls="--", lw=0.8)
            a2.text(fr, a2.get_ylim()[1], f" V{k}", va="top", fontsize=8)
    a2.set_xlabel("frequency [Hz]")
    a2.set_ylabel("PSD [m²/Hz]")
    a2.set_title("spectrum (Welch); dashed: FE vertical modes")
    a2.legend(fontsize=LEGEND_SIZE, loc="lower left")
    fig.tight_layout()
    return fig


def contact_sheet(frames: dict[str, np.ndarray], *, cols: int = 4):
    """First frames of several cases on one sheet (the paper's Fig. 4).

    Parameters
    ----------
    frames : dict of str to ndarray
        Title -> frame (grey levels 0-255), all of one size.
    cols : int, optional
        Frames per row.

    Returns
    -------
    matplotlib.figure.Figure
        The sheet.
    """
    n = len(frames)
    rows = int(np.ceil(n / cols))
    h, w = next(iter(frames.values())).shape[:2]
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 4 * rows * h / w + 0.4 * rows))
    for ax in np.ravel(axes):
        ax.set_axis_off()
    for ax, (name, fr) in zip(np.ravel(axes), frames.items()):
        ax.imshow(fr, cmap="gray", vmin=0, vmax=255)
        ax.set_title(name, fontsize=9)
    fig.tight_layout()
    return fig


def plot_refined_points(frame: np.ndarray, labels, picked: np.ndarray, refined: np.ndarray,
                        true: np.ndarray | None = None, *, zoom: tuple[str, ...] = (),
                        half: float = 12.0):
    """The paper's Fig. 5(a): picked (cyan), GA-refined (red stars) and, for
    synthetic data, true (black +, the truth's colour) points over the first frame, with zoomed
    panels around the points named in ``zoom``.

    Parameters
    ----------
    frame : ndarray, shape (h, w)
        The first frame.
    labels : sequence of str
        The points' labels.
    picked, refined : ndarray, shape (n, 2)
        Picked and refined (u, v) [px].
    true : ndarray, shape (n, 2), optional
        True (u, v) [px] (synthetic data).
    zoom : tuple of str, optional
        Labels of the points given a zoomed panel each.
    half : float, optional
        Half width of a zoomed panel [px].

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    labels = list(labels)
    nz = len(zoom)
    fig = plt.figure(figsize=(13, 5.2 + (3.2 if nz else 0)))
    gs = fig.add_gridspec(2 if nz else 1, max(nz, 1), height_ratios=(1.7, 1) if nz else None)
    ax = fig.add_subplot(gs[0, :])
    panels = [ax] + [fig.add_subplot(gs[1, k]) for k in range(nz)]
    for a in panels:
        a.imshow(frame, cmap="gray", vmin=0, vmax=255, interpolation="nearest")
        a.scatter(picked[:, 0], picked[:, 1], s=60, facecolors="none", edgecolors="cyan",
                  lw=1.3, label="picked")
        a.scatter(refined[:, 0], refined[:, 1], s=70, marker="*", c="red", label="GA-refined")
        if true is not None:
            a.scatter(true[:, 0], true[:, 1], s=80, marker="+", c=SOURCE_COLOURS["truth"],
                      linewidths=1.5, label="true")
    for a, name in zip(panels[1:], zoom):
        k = labels.index(name)
        c = true[k] if true is not None else picked[k]
        a.set_xlim(c[0] - half, c[0] + half)
        a.set_ylim(c[1] + half, c[1] - half)
        a.set_title(name, fontsize=9)
        a.set_xticks([])
        a.set_yticks([])
    for lab, p in zip(labels, picked):
        ax.annotate(lab, p, xytext=(4, -6), textcoords="offset points", color="cyan",
                    fontsize=7)
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title("picked, GA-refined and true points (first frame)")
    fig.tight_layout()
    return fig


def plot_convergence(history: np.ndarray, *, ax=None, label: str = "best Eq. 5",
                     unit_scale: float = 1e3, unit: str = "mm",
                     quantity: str = "RMS back-projection error"):
    """GA convergence: the best objective per generation (``quantity`` names it).

    Parameters
    ----------
    history : ndarray, shape (generations,)
        The best objective of each generation.
    ax : matplotlib.axes.Axes, optional
        Drawn into (default: a new figure).
    label : str, optional
        The line's legend label.
    unit_scale : float, optional
        Factor from ``history``'s unit to ``unit``.
    unit, quantity : str, optional
        The y-axis label's unit and quantity.

    Returns
    -------
    matplotlib.figure.Figure
        The figure of ``ax``.
    """
    if ax is None:
        fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(np.arange(1, len(history) + 1), unit_scale * np.asarray(history), marker=".",
            label=label)
    ax.set_xlabel("generation")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_ylabel(f"{quantity} [{unit}]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=LEGEND_SIZE)
    ax.figure.tight_layout()
    return ax.figure


def plot_roi_features(frame: np.ndarray, tracking: xr.Dataset, point: str):
    """The paper's Fig. 5(b): features of one ROI, kept and dropped (by which filter).

    Parameters
    ----------
    frame : ndarray, shape (h, w)
        The first frame.
    tracking : xarray.Dataset
        Stage 03's dataset (``track``, ``feature_point``, ``dropped_by``,
        ``reference_uv`` and the ``tracking_settings`` attribute).
    point : str
        The sensor point whose ROI is drawn.

    Returns
    -------
    matplotlib.figure.Figure
        The ROI and its features at the first frame.
    """
    settings = json.loads(tracking.attrs["tracking_settings"])
    half = settings["roi_size"] / 2
    c = tracking.reference_uv.sel(point=point).values
    sel = tracking.feature_point.values == point
    if "keyframe" in tracking:                  # features re-detected later are not in frame 0
        sel &= tracking.keyframe.values == 0
    xy = tracking.track.values[0][sel]
    why = tracking.dropped_by.values[sel]
    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    ax.imshow(frame, cmap="gray", vmin=0, vmax=255, interpolation="nearest")
    styles = {"": ("red", "o", "kept"), "lost": ("tab:orange", "x", "lost"),
              "rmse": ("cyan", "s", "dropped: RMSE band"), "svd": ("yellow", "^",
                                                                   "dropped: SVD similarity")}
    for key, (color, marker, label) in styles.items():
        m = why == key
        if m.any():
            edge = {} if marker == "x" else {"edgecolors": "k"}  # "x" has no face to edge
            ax.scatter(xy[m, 0], xy[m, 1], c=color, marker=marker, s=28, label=label,
                       linewidths=0.4, **edge)
    ax.add_patch(plt.Rectangle((c[0] - half, c[1] - half), 2 * half, 2 * half, fill=False,
                               ec="lime", lw=1.2))
    ax.set_xlim(c[0] - 1.3 * half, c[0] + 1.3 * half)
    ax.set_ylim(c[1] + 1.3 * half, c[1] - 1.3 * half)
    ax.legend(fontsize=LEGEND_SIZE, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.set_title(f"ROI of {point}: {int((why == '').sum())} of {len(why)} features kept")
    fig.tight_layout()
    return fig


def plot_member_masks(frame: np.ndarray, masks: dict, centres: np.ndarray, labels, *,
                      half_size: int, features: dict | None = None, cols: int = 4):
    """Each sensor's member mask over its window of the first frame (stage 03).

    Parameters
    ----------
    frame : ndarray, shape (h, w)
        The first frame (grey).
    masks : dict
        label → ndarray of bool, shape (h, w): the sensor's mask.
    centres : ndarray, shape (point, 2)
        The sensors [px] (u column, v row), the windows' centres.
    labels : sequence of str
        The sensors drawn, in order.
    half_size : int
        Half the window drawn around each sensor [px] (the ROI's: its square is
        outlined).
    features : dict, optional
        label → ndarray (n, 2): features to mark [px] (e.g. the kept ones).
    cols : int, optional
        Panels per row.

    Returns
    -------
    matplotlib.figure.Figure
        One panel per sensor: the frame, the mask's pixels tinted red and outlined,
        the ROI in green, the features as yellow dots.
    """
    from matplotlib.colors import ListedColormap

    n = len(labels)
    rows = max(1, int(np.ceil(n / cols)))
    fig, axes = plt.subplots(rows, cols, figsize=(2.4 * cols, 2.5 * rows), squeeze=False)
    pad = int(np.ceil(0.3 * half_size)) + 1
    tint = ListedColormap([(0, 0, 0, 0), (1.0, 0.1, 0.1, 0.45)])
    for ax, lab, c in zip(axes.flat, labels, np.asarray(centres, float)):
        cu, cv = int(round(c[0])), int(round(c[1]))
        r = half_size + pad
        u0, v0 = max(cu - r, 0), max(cv - r, 0)
        u1, v1 = min(cu + r + 1, frame.shape[1]), min(cv + r + 1, frame.shape[0])
        ext = (u0 - 0.5, u1 - 0.5, v1 - 0.5, v0 - 0.5)
        ax.imshow(frame[v0:v1, u0:u1], cmap="gray", vmin=0, vmax=255, extent=ext,
                  interpolation="nearest")
        m = masks.get(lab)
        if m is not None:
            crop = np.asarray(m[v0:v1, u0:u1], bool)
            ax.imshow(crop.astype(int), cmap=tint, vmin=0, vmax=1, extent=ext,
                      interpolation="nearest")
            if crop.any():
                ax.contour(np.arange(u0, u1), np.arange(v0, v1), crop.astype(float), [0.5],
                           colors="red", linewidths=0.8)
            title = f"{lab}: {int(crop.sum())} px"
        else:
            title = f"{lab}: no mask"
        if features is not None and lab in features and len(features[lab]):
            xy = np.asarray(features[lab], float)
            ax.scatter(xy[:, 0], xy[:, 1], s=9, c="yellow", edgecolors="k", linewidths=0.3)
        ax.add_patch(plt.Rectangle((cu - half_size - 0.5, cv - half_size - 0.5),
                                   2 * half_size + 1, 2 * half_size + 1, fill=False,
                                   ec="lime", lw=0.9))
        ax.set_xlim(ext[0], ext[1])
        ax.set_ylim(ext[2], ext[3])
        ax.set_title(title, fontsize=8)
        ax.set_xticks([])
        ax.set_yticks([])
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    fig.tight_layout()
    return fig


def plot_track_comparison(time: np.ndarray, truth: np.ndarray, series: dict, *,
                          axis_name: str = "v", t_max: float | None = None,
                          point: str | None = None):
    """The paper's Fig. 5(c): one node's pixel displacement under several
    settings against the truth, with each setting's error std in the legend.
    ``truth=None`` (a user's case): the series alone, one panel. ``point``:
    the sensor shown, named in the title.

    Parameters
    ----------
    time : ndarray, shape (n,)
        Time [s].
    truth : ndarray, shape (n,) or None
        The true pixel displacement [px].
    series : dict of str to ndarray
        Setting's name -> its pixel displacement (n,) [px].
    axis_name : str, optional
        The image axis ("u" or "v"), for the labels.
    t_max : float, optional
        Draw up to this time [s] (the error std is of the whole record).
    point : str, optional
        The sensor's label.

    Returns
    -------
    matplotlib.figure.Figure
        The series over the truth, and their errors below (with a truth).
    """
    m = slice(None) if t_max is None else time <= t_max
    title = (f"sensor {point}: " if point else "") + f"{axis_name} pixel displacement"
    if truth is None:
        fig, ax = plt.subplots(figsize=(11, 3.4))
        ax.set_title(title, fontsize=10)
        for (name, y), c in zip(series.items(), _camera_shades(len(series))):
            ax.plot(time[m], y[m], lw=0.9, color=c, label=name)
        ax.set_ylabel(f"{axis_name} displacement [px]")
        ax.set_xlabel("time [s]")
        ax.legend(fontsize=LEGEND_SIZE, loc="upper left", bbox_to_anchor=(1.01, 1.0))
        fig.tight_layout()
        return fig
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(11, 6), sharex=True)
    a1.set_title(title + ", tracked against the truth", fontsize=10)
    a1.plot(time[m], truth[m], color=SOURCE_COLOURS["truth"], lw=1.6, label="truth")
    for (name, y), c in zip(series.items(), _camera_shades(len(series))):
        e = np.nanstd(y - truth)
        a1.plot(time[m], y[m], lw=0.9, color=c, label=f"{name} (error std {e:.3f} px)")
        a2.plot(time[m], (y - truth)[m], lw=0.8, color=c, label=name)
    a1.set_ylabel(f"{axis_name} displacement [px]")
    a2.set_ylabel("error [px]")
    a2.set_xlabel("time [s]")
    a1.legend(fontsize=LEGEND_SIZE, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    a2.axhline(0, color="k", lw=0.5)
    fig.tight_layout()
    return fig


def plot_node_errors(before: np.ndarray, after: np.ndarray, labels, *,
                     names=("INV, nominal geometry", "optimised INV (proposed)")):
    """The paper's Fig. 6(c): per-node error std before and after [mm].

    Parameters
    ----------
    before, after : ndarray, shape (node, 2)
        Error std of x and z [m]; bars show their mean (none for a node without a
        measurement).
    labels : sequence of str
        The nodes' labels.
    names : tuple of str, optional
        Legend labels of ``before`` and ``after``.

    Returns
    -------
    matplotlib.figure.Figure
        The bar chart.
    """
    x = np.arange(len(labels))
    fig, ax = plt.subplots(figsize=(11, 3.6))
    light, dark = _camera_shades(2)

    def node_mean(e):   # a node without a measurement: no bar (and no empty-slice warning)
        e = np.asarray(e, float)
        n = np.isfinite(e).sum(axis=1)
        return np.where(n > 0, np.nansum(e, axis=1) / np.maximum(n, 1), np.nan)
    ax.bar(x - 0.2, 1e3 * node_mean(before), 0.4, color=light, label=names[0])
    ax.bar(x + 0.2, 1e3 * node_mean(after), 0.4, color=dark, label=names[1])
    ax.set_xticks(x, labels)
    ax.set_ylabel("error std [mm]")
    ax.set_title("undamaged case: error per sensor (mean of x and z)")
    ax.legend()
    fig.tight_layout()
    return fig


def plot_psd_compare(time: np.ndarray, truth: np.ndarray, est: np.ndarray, *, nperseg: int,
                     label: str = "", fe_frequencies=None, intervals=None):
    """The paper's Fig. 8(a): PSD of one node, truth against the camera estimate.

    Parameters
    ----------
    time : ndarray, shape (n,)
        Uniform time [s].
    truth, est : ndarray, shape (n,)
        True and estimated displacement [m].
    label : str, optional
        Appended to the title.
    nperseg : int
        Welch segment length [samples] (a case's ``modal.nperseg``; at most the
        record's).
    fe_frequencies : sequence of float, optional
        FE exact frequencies [Hz], dashed lines.
    intervals : array_like, shape (mode, 2), optional
        The camera's frequency intervals [Hz], shaded (non-finite ones skipped).

    Returns
    -------
    matplotlib.figure.Figure
        The two Welch spectra [m²/Hz].
    """
    from scipy.signal import welch

    fs = 1.0 / float(time[1] - time[0])
    fig, ax = plt.subplots(figsize=(8, 3.6))
    for y, name, c in ((truth, "truth", SOURCE_COLOURS["truth"]),
                       (est, "camera (proposed)", SOURCE_COLOURS["camera"])):
        f, p = welch(y, fs=fs, nperseg=min(nperseg, len(y)))
        ax.semilogy(f, p, color=c, lw=1.0, label=name)
    for i, fr in enumerate(fe_frequencies if fe_frequencies is not None else []):
        ax.axvline(fr, color=SOURCE_COLOURS["fe"], ls="--", lw=0.7,
                   label="FE exact, vertical modes" if i == 0 else None)
    for i, (lo, hi) in enumerate(intervals if intervals is not None else []):
        if np.isfinite(lo) and np.isfinite(hi):
            ax.axvspan(lo, hi, color=SOURCE_COLOURS["camera"], alpha=0.18, lw=0,
                       label="camera's frequency interval" if i == 0 else None)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("PSD [m²/Hz]")
    ax.set_title(f"power spectral density {label}")
    ax.legend(fontsize=LEGEND_SIZE)
    fig.tight_layout()
    return fig


def plot_mode_shapes(shapes_a: np.ndarray, shapes_b: np.ndarray, labels, *,
                     title: str = "", macs=None, names=("truth", "camera"),
                     sources=("truth", "camera"), stations=None, intervals_b=None):
    """The paper's Fig. 7: mode shapes at the sensors, two sources side by side.

    Parameters
    ----------
    shapes_a, shapes_b : ndarray, shape (mode, 16)
        Sensors S1-S8 on the bottom chord and S9-S16 on the top chord (drawn
        solid and dashed), unit norm; ``shapes_b`` is signed to match ``shapes_a``.
    labels : sequence of str
        The sensors' labels (not drawn: the x axis is the station).
    title : str, optional
        The figure's title.
    macs : sequence of float, optional
        Per mode, the MAC shown in its panel's title.
    names : tuple of str, optional
        Legend labels of the two sources.
    sources : tuple of str, optional
        Keys of :data:`SOURCE_COLOURS` giving each series its colour
        (e.g. ("camera", "twin") for Fig. 10b).
    stations : array_like, shape (8,), optional
        The sensors' station numbers along the span (default 3-10).
    intervals_b : array_like, shape (mode, 2, 16), optional
        The second source's interval of each shape component (low, high), drawn
        as error bars.

    Returns
    -------
    matplotlib.figure.Figure
        One panel per mode.
    """
    stations = np.arange(3, 11) if stations is None else np.asarray(stations)
    ca, cb = (SOURCE_COLOURS[k] for k in sources)
    n = shapes_a.shape[0]
    fig, axes = plt.subplots(1, n, figsize=(4.2 * n, 3.4), squeeze=False, sharey=True)
    for k, ax in enumerate(axes[0]):
        a, b = shapes_a[k], shapes_b[k]
        sg = np.sign(np.nansum(a * b)) or 1.0
        b = b * sg
        for sl, ls in ((slice(0, 8), "-"), (slice(8, 16), "--")):
            ax.plot(stations, a[sl], ls, color=ca, marker="o", ms=3)
            ax.plot(stations, b[sl], ls, color=cb, marker="x", ms=5)
            if intervals_b is not None:
                lo, hi = np.sort(sg * np.asarray(intervals_b[k])[:, sl], axis=0)
                # the interval is bias-corrected: it need not hold the estimate itself
                ax.vlines(stations, lo, hi, color=cb, lw=0.8)
        t = f"mode {k + 1}" + (f", MAC {macs[k]:.3f}" if macs is not None else "")
        ax.set_title(t, fontsize=10)
        ax.set_xlabel("station along the span")
        ax.set_xticks(stations)
        ax.axhline(0, color="0.8", lw=0.6, zorder=0)
    axes[0, 0].set_ylabel("vertical shape (unit norm)")
    handles = [plt.Line2D([], [], color=ca, marker="o", ms=3, label=names[0]),
               plt.Line2D([], [], color=cb, marker="x", ms=5, label=names[1]),
               plt.Line2D([], [], color="0.3", label="bottom chord (S1-S8)"),
               plt.Line2D([], [], color="0.3", ls="--", label="top chord (S9-S16)")]
    fig.legend(handles=handles, loc="lower center", ncol=4, fontsize=LEGEND_SIZE,
               frameon=False)
    fig.suptitle(title)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    return fig


def plot_table3(table, floor: float | None = None):
    """Table 3 as bars: mean error std per method, ours against the paper's.

    Parameters
    ----------
    table : pandas.DataFrame
        :func:`trussnb.evaluate.report.table3_table` (columns
        (method, "ours"|"paper") in 1e-4 m, a "mean" row).
    floor : float, optional
        The mean tracking-noise floor of the same cases [1e-4 m]
        (:func:`trussnb.evaluate.report.floor_table`), drawn as a line.

    Returns
    -------
    matplotlib.figure.Figure
    """
    methods = list(dict.fromkeys(m for m, _ in table.columns))
    body = table.drop(index="mean")
    ours = body.xs("ours", axis=1, level=1)[methods]
    pap = body.xs("paper", axis=1, level=1)[methods]
    fig, ax = plt.subplots(figsize=(9, 4.0))
    x = np.arange(len(methods))
    ax.bar(x - 0.2, ours.mean().values, 0.4, color=SOURCE_COLOURS["camera"],
           label=f"trussnb (camera), mean of {len(ours)} case(s)")
    for k in range(len(ours)):
        ax.plot(x - 0.2, ours.values[k], ".", color="navy", ms=3)
    shown = pap.dropna(how="all")
    if len(shown):
        ax.bar(x + 0.2, shown.mean().values, 0.4, color=SOURCE_COLOURS["paper"],
               label=f"paper, mean of its {len(shown)} printed case(s)")
    if floor is not None and np.isfinite(floor):
        ax.axhline(floor, color="crimson", ls="--", lw=1.2,
                   label=f"tracking-noise floor of a one-point conversion ({floor:.3f})")
    ax.set_xticks(x, methods, fontsize=9, rotation=30, ha="right")
    ax.set_ylabel("error std [1e-4 m]")
    ax.set_title("Table 3: displacement error by method (lower is better)")
    ax.legend(fontsize=LEGEND_SIZE, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    return fig


def plot_correlation_heatmap(rho: xr.DataArray):
    """The paper's Fig. 9: Eq. 12 for every sensor and case (shown as 1 − ρ).

    Parameters
    ----------
    rho : xarray.DataArray
        ρ (case, point) [1]; NaN (no measurement) is drawn hatched, "n/a".

    Returns
    -------
    matplotlib.figure.Figure
        The heat map with each value written in its cell.
    """
    fig, ax = plt.subplots(figsize=(10, 0.45 * rho.sizes["case"] + 1.5))
    im = ax.imshow(1 - rho.values, cmap="viridis", aspect="auto")
    light = np.nanmin(1 - rho.values) + 0.6 * np.ptp(np.nan_to_num(1 - rho.values))
    ax.set_xticks(range(rho.sizes["point"]), rho.point.values, fontsize=8)
    ax.set_yticks(range(rho.sizes["case"]), rho.case.values, fontsize=8)
    blank = 0
    for i in range(rho.sizes["case"]):
        for j in range(rho.sizes["point"]):
            v = rho.values[i, j]
            if not np.isfinite(v):   # a sensor with no measurement: every track filtered
                blank += 1
                ax.add_patch(plt.Rectangle((j - 0.5, i - 0.5), 1, 1, fc="0.85", ec="0.5",
                                           hatch="///", lw=0.5))
                ax.text(j, i, "n/a", ha="center", va="center", fontsize=7, color="k")
                continue
            ax.text(j, i, f"{v:.3f}", ha="center", va="center", fontsize=7,
                    color="k" if 1 - v > light else "w")
    fig.colorbar(im, ax=ax, label="1 − ρ")
    ax.set_title("correlation coefficient (Eq. 12) of the vertical displacement, truth vs camera"
                 + ("\nn/a: no measurement (every track of that sensor lost or filtered out)"
                    if blank else ""), fontsize=10)
    fig.tight_layout()
    return fig


def plot_twin_comparison(cases, truth, camera, twin, *, camera_ci=None):
    """The paper's Fig. 11 (frequencies): truth, camera and damaged twin per case.

    Parameters
    ----------
    cases : sequence of str
        The cases (x tick labels).
    truth, camera, twin : ndarray, shape (n_cases, 3)
        Frequencies [Hz] of the vertical modes.
    camera_ci : array_like, shape (n_cases, 3, 2), optional
        The camera's frequency intervals [Hz] (error bars).

    Returns
    -------
    matplotlib.figure.Figure
        One panel per vertical mode.
    """
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.4))
    x = np.arange(len(cases))
    for k, ax in enumerate(axes):
        ax.plot(x, truth[:, k], "o", color=SOURCE_COLOURS["truth"],
                label="truth (same estimator)")
        ax.plot(x, camera[:, k], "x", color=SOURCE_COLOURS["camera"], ms=8, label="camera")
        if camera_ci is not None:
            ci = np.asarray(camera_ci)[:, k]          # bias-corrected: need not hold the x
            ax.vlines(x, ci[:, 0], ci[:, 1], color=SOURCE_COLOURS["camera"], lw=1.0,
                      label="camera's interval" if k == 0 else None)
        ax.plot(x, twin[:, k], "s", mfc="none", color=SOURCE_COLOURS["twin"],
                label="tuned twin, damaged")
        ax.set_xticks(x, cases, rotation=60, fontsize=9)
        ax.tick_params(axis="y", labelsize=9)
        ax.set_title(f"vertical mode {k + 1}")
        ax.set_ylabel("frequency [Hz]")
    handles, names = axes[0].get_legend_handles_labels()
    fig.legend(handles, names, loc="lower center", ncol=3, fontsize=LEGEND_SIZE,
               frameon=False)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    return fig


def plot_record_convergence(conv, *, target: float = 2e-3, labels=None):
    """EFDD error against the record length, one panel per vertical mode.

    Parameters
    ----------
    conv : xarray.Dataset or sequence of them
        From :func:`trussnb.evaluate.long_record.record_convergence` (``error``,
        ``random_limit``, dims duration × mode); several (e.g. force bands or
        segment lengths) are drawn side by side.
    target : float
        The relative error aimed at (drawn as a band).
    labels : sequence of str, optional
        One per dataset (default from its ``nperseg`` and ``band_hz``).

    Returns
    -------
    matplotlib.figure.Figure
        One panel per mode: the errors [%] and ±√(ζ/(2π f T)) of the first dataset.
    """
    convs = [conv] if isinstance(conv, xr.Dataset) else list(conv)
    if not convs:
        raise ValueError("plot_record_convergence needs at least one dataset")
    if labels is None:
        labels = [f"nperseg {c.attrs.get('nperseg', '?')}, force band "
                  f"{c.attrs.get('band_hz', 0):.0f} Hz" for c in convs]
    if len(labels) != len(convs):
        raise ValueError(f"{len(convs)} datasets but {len(labels)} labels")
    modes = convs[0].mode.values
    fig, axes = plt.subplots(1, len(modes), figsize=(4.3 * len(modes), 3.6), sharey=True,
                             squeeze=False)
    markers = "osd^v"
    for j, ax in enumerate(axes[0]):
        ax.axhspan(-100 * target, 100 * target, color="0.9", zorder=0,
                   label=f"±{100 * target:.1f} % target")
        ax.axhline(0, color="0.5", lw=0.6)
        for i, (c, lab) in enumerate(zip(convs, labels)):
            T = c.duration.values
            ax.semilogx(T, 100 * c.error.values[:, j], marker=markers[i % len(markers)],
                        ms=4, lw=1.0, label=lab)
        lim = convs[0]
        T = lim.duration.values
        ax.semilogx(T, 100 * lim.random_limit.values[:, j], "k--", lw=0.8,
                    label="±√(ζ/(2π f T))")
        ax.semilogx(T, -100 * lim.random_limit.values[:, j], "k--", lw=0.8)
        f = float(lim.fe_frequency.values[j])
        z = float(lim.modal_damping.values[j])
        ax.set_title(f"mode {modes[j]}: FE {f:.2f} Hz, ζ {100 * z:.2f} %", fontsize=9)
        ax.set_xlabel("record length T [s]")
        ticks = np.unique(np.concatenate([c.duration.values for c in convs]))
        ax.set_xticks(ticks, [f"{t:g}" for t in ticks], fontsize=8)
        ax.xaxis.set_minor_formatter(plt.NullFormatter())
    axes[0, 0].set_ylabel("EFDD − FE exact [%]")
    handles, names = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, names, loc="lower center", ncol=len(names), fontsize=LEGEND_SIZE,
               frameon=False)
    case = convs[0].attrs.get("case", "")
    fig.suptitle(f"{case}: identification error vs record length".strip(": "), fontsize=10)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    return fig


def plot_realism(checks: dict):
    """The realism checks of the field world's camera, six panels (see
    :func:`trussnb.synth.realism.realism_checks` for what each array is).

    Parameters
    ----------
    checks : dict
        :func:`trussnb.synth.realism.realism_checks`'s result (``frames``,
        ``distortion``, ``ego``, ``row_time``, ``noise``, ``compression``).

    Returns
    -------
    matplotlib.figure.Figure
        The panels on a 3 × 4 grid.
    """
    fig = plt.figure(figsize=(13, 11))
    gs = fig.add_gridspec(3, 4)
    field, paper = checks["frames"]
    for k, (img, name) in enumerate(((paper, "paper world"), (field, "field world"))):
        ax = fig.add_subplot(gs[0, 2 * k:2 * k + 2])
        ax.imshow(img, cmap="gray", vmin=0, vmax=255)
        ax.set_title(f"frame 0, {name}", fontsize=10)
        ax.set_axis_off()
    grid, moved, lens = checks["distortion"]
    ax = fig.add_subplot(gs[1, 0:2])
    shift = np.linalg.norm(moved - grid, axis=1)
    gain = 0.05 * max(grid[:, 0].max(), 1.0) / max(shift.max(), 1e-9)
    ax.plot(grid[:, 0], grid[:, 1], "+", color="0.6", ms=4, label="pinhole")
    ax.quiver(grid[:, 0], grid[:, 1], moved[:, 0] - grid[:, 0], moved[:, 1] - grid[:, 1],
              color="tab:red", angles="xy", scale_units="xy", scale=1.0 / gain, width=0.003,
              label=f"lens: {lens} (× {gain:.0f})")
    ax.set_title(f"lens distortion (largest shift {shift.max():.1f} px)", fontsize=10)
    ax.invert_yaxis()
    ax.set_aspect("equal")
    ax.legend(fontsize=LEGEND_SIZE, loc="lower right")
    (f_e, p_e), (f_s, p_s), dist = checks["ego"]
    ax = fig.add_subplot(gs[1, 2:4])
    ax.loglog(f_s[1:], p_s[1:], color=SOURCE_COLOURS["truth"], lw=1, label="structure, mid-span z")
    if np.any(p_e[1:] > 0):
        ax.loglog(f_e[1:], p_e[1:], color="tab:purple", lw=1,
                  label=f"camera ego-motion × {dist:.1f} m")
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("PSD [m²/Hz]")
    ax.set_title("ego-motion against the structure's motion", fontsize=10)
    ax.legend(fontsize=LEGEND_SIZE)
    rows, delay = checks["row_time"]
    ax = fig.add_subplot(gs[2, 0])
    ax.plot(1e3 * delay, rows, color="tab:blue")
    ax.invert_yaxis()
    ax.set_xlabel("exposure delay [ms]")
    ax.set_ylabel("image row")
    ax.set_title("rolling shutter: row time", fontsize=10)
    noise, level = checks["noise"]
    ax = fig.add_subplot(gs[2, 1])
    ax.hist(noise, bins=np.arange(-12.5, 13.5, 1.0), color="0.4")
    ax.set_xlabel("frame − noise-free render [grey levels]")
    ax.set_title(f"sensor noise (std {noise.std():.2f}, mean grey {level:.0f})", fontsize=10)
    coded, clean, codec = checks["compression"]
    for k, (img, name) in enumerate(((clean, "noise-free render"), (coded, f"decoded {codec}"))):
        ax = fig.add_subplot(gs[2, 2 + k])
        ax.imshow(np.kron(img, np.ones((4, 4))), cmap="gray", vmin=0, vmax=255,
                  interpolation="nearest")
        ax.set_title(f"{name}, 4× zoom", fontsize=10)
        ax.set_axis_off()
    fig.tight_layout()
    return fig


def plot_ablation(ds: xr.Dataset, conversions=("OPTME_INV", "proposed", "OPTME_MX")):
    """Bar chart of an ablation (:mod:`trussnb.evaluate.ablation`): Table 3's mean error
    [1e-4 m] per configuration, one bar per conversion, with the spread over the cases
    (min–max) as whiskers.

    Parameters
    ----------
    ds : xarray.Dataset
        :func:`trussnb.evaluate.ablation.collect`'s dataset (``error_std`` (config,
        case, conversion) [m]).
    conversions : sequence of str, optional
        The conversions drawn.

    Returns
    -------
    matplotlib.figure.Figure
        The bar chart.
    """
    e = 1e4 * ds.error_std.sel(conversion=list(conversions))
    mean = e.mean("case", skipna=True)
    lo, hi = e.min("case", skipna=True), e.max("case", skipna=True)
    configs = [str(c) for c in ds.config.values]
    x = np.arange(len(configs))
    w = 0.8 / len(conversions)
    fig, ax = plt.subplots(figsize=(1.3 * len(configs) + 2, 3.6))
    for k, conv in enumerate(conversions):
        m = mean.sel(conversion=conv).values
        err = np.vstack([m - lo.sel(conversion=conv).values, hi.sel(conversion=conv).values - m])
        ax.bar(x + (k - (len(conversions) - 1) / 2) * w, m, w, yerr=err, capsize=2,
               label=conv.replace("OPTME_", ""))
    ax.set_xticks(x, configs, rotation=20, ha="right")
    ax.set_ylabel("error std [1e-4 m]")
    ax.set_title(f"Table 3 with each compensation off in turn ({ds.sizes['case']} cases; "
                 f"whiskers: min-max)")
    ax.legend(frameon=False, ncol=len(conversions))
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    return fig


def plot_found_modes(modal: xr.Dataset):
    """The modes found without a prior (a user case): the singular values of the
    CSD matrix with each mode's line marked, and each mode's vertical shape at the
    measurement points (the whole record).

    Parameters
    ----------
    modal : xarray.Dataset
        A user case's ``modal_id`` (``singular_values`` (frequency, singular),
        ``frequency_efdd`` — or ``frequency_estimate``, the case's estimator's, where
        stored — and ``shape`` per record and mode).

    Returns
    -------
    matplotlib.figure.Figure
        The spectrum beside the shapes.
    """
    rec = modal.isel(record=-1)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 3.8), gridspec_kw={"width_ratios": [3, 2]})
    f = modal.frequency.values
    shades = _camera_shades(modal.sizes["singular"])
    sv = modal.singular_values.values
    for j, c in zip(range(modal.sizes["singular"]), shades):
        a1.semilogy(f, sv[:, j], color=c, lw=1.0, label=f"s{j + 1}")
    a1.set_ylim(np.nanmin(sv[:, 0]) / 1e3, 3 * np.nanmax(sv[:, 0]))   # s1's range and below
    est = rec["frequency_estimate" if "frequency_estimate" in rec else "frequency_efdd"]
    for m, fe in zip(rec.mode.values, est.values):
        a1.axvline(fe, color="k", lw=0.6, ls="--")
        a1.annotate(f"{int(m)}: {fe:.2f} Hz", (fe, a1.get_ylim()[1]), rotation=90, va="top",
                    ha="right", fontsize=8)
    a1.set_xlabel("frequency [Hz]")
    a1.set_ylabel("singular value [m²/Hz]")
    a1.legend(fontsize=LEGEND_SIZE)
    x = np.arange(modal.sizes["point"])
    for m, c in zip(rec.mode.values, _camera_shades(len(rec.mode))):
        a2.plot(x, rec.shape.sel(mode=m).values, "o-", color=c, ms=3, lw=1,
                label=f"mode {int(m)}")
    a2.axhline(0, color="k", lw=0.5)
    a2.set_xticks(x, [str(p) for p in modal.point.values], rotation=90, fontsize=7)
    a2.set_ylabel("vertical shape [1]")
    a2.legend(fontsize=LEGEND_SIZE)
    fig.tight_layout()
    return fig


def plot_localisation(damage: xr.Dataset, *, true_member: int | None = None):
    """Where is the damage: the ranked members' least J, and J of the best
    member over the reductions with the interval's threshold.

    Parameters
    ----------
    damage : xarray.Dataset
        The ``damage`` dataset of stage 06b.
    true_member : int, optional
        The FE member (position in the structure's member list) to mark
        (evaluation only); the title says when it is not among the candidates.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from scipy import stats

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 3.6))
    J = damage.candidate_objective.values
    # a member is named by its Table 1 number where it has one, else "FE <position>"
    names = [f"{i}" if i else f"FE {m}" for m, i in
             zip(damage.candidate_member.values, damage.candidate_index.values)]
    colours = [SOURCE_COLOURS["camera"]] * len(J)
    shown = true_member is not None and true_member in {int(m) for m in
                                                        damage.candidate_member.values}
    if shown:
        colours = [SOURCE_COLOURS["truth"] if int(m) == true_member else c
                   for m, c in zip(damage.candidate_member.values, colours)]
    a1.bar(np.arange(len(J)), J - J.min() + 1e-3, color=colours)
    a1.set_yscale("log")
    a1.set_xticks(np.arange(len(J)), names, fontsize=7)
    a1.set_xlabel("member (Table 1 number; FE position where it has none)")
    a1.set_ylabel("J − J_min")
    chi = stats.chi2.ppf(damage.attrs["level"], 1)
    a1.axhline(chi, color="k", lw=0.7, ls="--", label=f"χ²₁({damage.attrs['level']:.0%})")
    a1.legend(fontsize=LEGEND_SIZE)
    note = ("" if true_member is None else " (the truth's member marked)" if shown
            else f" (the truth's member is not among these {len(J)})")
    a1.set_title("ranked candidates" + note, fontsize=10)
    r, prof = damage.reduction.values, damage.profile.values
    a2.plot(r, prof, color=SOURCE_COLOURS["camera"], label="J of the best member")
    a2.axhline(np.nanmin(prof) + chi, color="k", lw=0.7, ls="--", label="J_min + χ²₁")
    lo, hi = (float(v) for v in damage.attrs["reduction_interval"])
    if np.isfinite(lo) and np.isfinite(hi) and hi > lo:
        a2.axvspan(lo, hi, color=SOURCE_COLOURS["camera"], alpha=0.25, lw=0,
                   label=f"interval {lo:.2f}–{hi:.2f}")
    else:
        a2.set_title("no interval: the profile does not cross the threshold", fontsize=9)
    a2.set_yscale("log")
    a2.set_xlabel("reduction of E of the best member")
    a2.set_ylabel("J")
    a2.legend(fontsize=LEGEND_SIZE)
    fig.tight_layout()
    return fig


def plot_stabilisation(result, f=None, S=None, *, n_sv: int = 3, f_max: float | None = None):
    """The stabilisation diagram of an SSI-cov run over the singular values of the CSD
    matrix: every pole at its frequency and model order (grey: unstable or not
    physical; blue: stable; black: in a mode), each mode's frequency dashed, and
    behind them the first ``n_sv`` singular values s_j(f) on a log axis of their own.

    Parameters
    ----------
    result : SSIResult
        From :func:`trussnb.method.modal_id.ssi_cov`.
    f : ndarray, shape (n_freq,), optional
        Frequencies of the singular values [Hz].
    S : ndarray, shape (n_freq, n), optional
        Singular values of the CSD matrix [(unit)²/Hz]
        (:func:`trussnb.method.modal_id.svd_spectrum`); None: none drawn.
    n_sv : int, optional
        Singular values drawn.
    f_max : float, optional
        Upper end of the frequency axis [Hz]; default fs / 2.

    Returns
    -------
    matplotlib.figure.Figure
        The diagram: ``fig.axes[0]`` the poles (model order), ``fig.axes[1]``
        the singular values (when given).
    """
    p = result.poles
    fig, ax = plt.subplots(figsize=(10, 4.5))
    ax2 = None
    if S is not None:
        ax2 = ax.twinx()
        shades = _camera_shades(min(n_sv, S.shape[1]))
        for j, c in zip(range(min(n_sv, S.shape[1])), shades):
            ax2.semilogy(f, S[:, j], color=c, lw=0.8, alpha=0.6, label=f"s{j + 1}", zorder=0)
        ax2.set_ylabel("singular value of the CSD [(unit)²/Hz]")
        ax.set_zorder(ax2.get_zorder() + 1)
        ax.patch.set_visible(False)
    labels = np.asarray(result.labels)
    good = p.stable & p.physical
    rest = ~good
    ax.plot(p.frequency[rest], p.order[rest], "x", color="0.7", ms=3, mew=0.6,
            label="unstable or not physical")
    free = good & (labels < 0)
    ax.plot(p.frequency[free], p.order[free], "o", color="tab:blue", ms=3, mfc="none",
            mew=0.7, label="stable")
    used = labels >= 0
    ax.plot(p.frequency[used], p.order[used], "o", color="k", ms=3, label="stable, in a mode")
    top = p.orders.max() * 1.45            # the modes' labels above the highest order
    x_max = p.fs / 2 if f_max is None else f_max
    for k, m in enumerate(result.modes):
        ax.axvline(m.frequency, color="k", lw=0.6, ls="--")
        close = k > 0 and m.frequency - result.modes[k - 1].frequency < 0.02 * x_max
        ax.annotate(f"{k + 1}: {m.frequency:.3f} Hz, {100 * m.damping:.2f} %",
                    (m.frequency, top), rotation=90, va="top",
                    ha="left" if close else "right", fontsize=7)
    ax.set_xlim(0, x_max)
    ax.set_ylim(0, top)
    ax.set_yticks([t for t in ax.get_yticks() if 0 <= t <= p.orders.max()])
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("model order")
    handles = ax.get_legend_handles_labels()
    if ax2 is not None:
        handles = [a + b for a, b in zip(handles, ax2.get_legend_handles_labels())]
    ax.legend(*handles, fontsize=LEGEND_SIZE, loc="upper center", ncol=6,
              bbox_to_anchor=(0.5, -0.13))
    ax.set_title(f"SSI-cov stabilisation diagram ({p.block_rows} block rows, "
                 f"{len(result.modes)} modes)", fontsize=10)
    fig.tight_layout()
    return fig
