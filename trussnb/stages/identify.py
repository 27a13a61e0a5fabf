"""Stage 05 (notebook ``05_modal_id``): modal identification of the measured displacements."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr

from trussnb.io.method_params import ModalParams
from trussnb.io import conventions as cv
from trussnb.io.case import case_file
from trussnb.method.modal_basics import aligned, best_match
from trussnb.method.modal_id import identify_modes, segment_length
from trussnb.method.timing import frame_clock_report, to_uniform_clock
from trussnb.method.uncertainty import bias_corrected_interval, bootstrap_modes, other_modes
from trussnb.model.prior import fe_prior
from trussnb.io.worlds import world_of
from trussnb.stages.table import folder_of, open_input

__all__ = ["identify_case", "records_of", "uncertainty_table", "Estimator", "SPEC_SSI"]

#: SSI-cov's settings on the SPEC truss (``modal.method: ssi``; 16 channels at 120 Hz):
#: 40 block rows (lags to 0.67 s), not the 16 of the default Toeplitz size
#: (:func:`trussnb.method.modal_id.block_rows_for`). The pair near the Nyquist frequency
#: (57.44 / 59.98 Hz in the paper world, MAC 0.996 at the sensors) needs the longer lags:
#: on tune records only (``benchmarks/bench_damage.py``'s tune seeds 500 000 + 100 k,
#: k = 0 … 19, paper world, undamaged) V3 was found by SSI in 14 of 20 12-s records
#: with 40 rows against 8 with 16 (60 s: 20 and 14; the pair split in 6 and 1 of 20 at
#: 12 s, 20 and 8 at 60 s); 24 and 32 rows found it in 7 and 10, 48 in 13 (the pair
#: split in 9) at 1.5 times 40's time. The default size stays for other structures: on
#: the deck of ``benchmarks/bench_auto_modes.py`` (tune seeds 1–10) 40 and 48 rows
#: split its close pair in 9 of 10 instead of 10, and 80 rows added 9 spurious modes.
SPEC_SSI = {"block_rows": 40}
#: What ``frequency_estimate`` and ``damping_estimate`` hold (``modal.method: ssi``).
_CHOSEN = "the case's estimate (SSI-cov's where SSI identified the mode, else EFDD's)"


@dataclass(frozen=True)
class Estimator:
    """Stage 05's estimator of one case: how a record is identified (§3.4–3.5).

    The one place it is set up. Stage 05 makes it from the case and its measured
    sensors (:meth:`of_record`); Table 4 and notebook 05 remake it from the stored
    ``modal_id`` (:meth:`of_modal`), so the truth is identified exactly as the
    camera's record was — the same rate, segment, estimator, components, sensors,
    bands and prior shapes.

    Each parameter is kept as the attribute of the same name.

    Parameters
    ----------
    fs : float
        Sampling rate [Hz].
    nperseg : int
        Welch segment length [samples] (``modal.nperseg``; a shorter record is
        analysed in one segment, :func:`~trussnb.method.modal_id.segment_length`).
    method : {"robust", "classic", "ssi"}
        The estimator of :func:`~trussnb.method.modal_id.identify_modes`.
    components : tuple of str
        Displacement components stacked into the channels, "z" among them.
    keep : ndarray of bool, shape (point,)
        The sensors measured throughout (the channels are these, per component).
    bands : list of (float, float) or None
        The FE prior's bands [Hz]; None: every mode the record shows is found.
    reference_shapes : list of ndarray or None
        The prior's shapes over the kept channels, unit norm (with ``bands``).
    ssi : dict or None, optional
        Keyword arguments of :func:`~trussnb.method.modal_id.ssi_cov` with
        ``method="ssi"`` (the SPEC truss's: :data:`SPEC_SSI`); None: its defaults.
    """

    fs: float
    nperseg: int
    method: str
    components: tuple[str, ...]
    keep: np.ndarray
    bands: list | None
    reference_shapes: list | None
    ssi: dict | None = None

    @classmethod
    def of_record(cls, fs: float, nperseg: int, method: str, components, keep,
                  spec_truss: bool) -> "Estimator":
        """The estimator of a record: the SPEC truss's FE prior (``spec_truss``) or none.

        Parameters
        ----------
        fs : float
            Sampling rate [Hz].
        nperseg : int
            Welch segment length [samples].
        method : {"robust", "classic", "ssi"}
            The estimator.
        components : sequence of str
            Components stacked, "z" among them.
        keep : array_like of bool, shape (point,)
            The sensors measured throughout.
        spec_truss : bool
            The structure is the SPEC truss: bands and shapes of the nominal FE prior
            (:func:`trussnb.model.prior.fe_prior`); else every mode is found.

        Returns
        -------
        Estimator
        """
        components, keep = tuple(components), np.asarray(keep, bool)
        bands = refs = None
        if spec_truss:
            bands, shapes = fe_prior(fs, components=components)[1:]
            keep_ch = np.tile(keep, len(components))
            refs = [s[keep_ch] / np.linalg.norm(s[keep_ch]) for s in shapes]
        return cls(float(fs), int(nperseg), method, components, keep, bands, refs,
                   dict(SPEC_SSI) if spec_truss and method == "ssi" else None)

    @classmethod
    def of_modal(cls, modal: xr.Dataset, *, nperseg: int | None = None) -> "Estimator":
        """The estimator stage 05 used for ``modal`` (its attributes and measured sensors).

        Parameters
        ----------
        modal : xarray.Dataset
            A ``modal_id`` of the SPEC truss (attributes ``fs``, ``nperseg``, and
            ``method``, ``components``: without them the "classic" estimator on "z").
        nperseg : int, optional
            Another segment length [samples] (default ``modal``'s).

        Returns
        -------
        Estimator
        """
        return cls.of_record(float(modal.attrs["fs"]), int(nperseg or modal.attrs["nperseg"]),
                             modal.attrs.get("method", "classic"),
                             str(modal.attrs.get("components", "z")).split(","),
                             np.isfinite(modal.shape.values[0, 0]), spec_truss=True)

    @property
    def others_ssi(self) -> dict | None:
        """How the bootstrap finds a record's other modes
        (:func:`trussnb.method.uncertainty.other_modes`' ``ssi``): by SSI-cov with this
        estimator's settings when its method is "ssi", else None (the detection)."""
        return dict(self.ssi or {}) if self.method == "ssi" else None

    @property
    def vertical_channels(self) -> slice:
        """The channels of the vertical component "z" among the stacked ones."""
        n = int(self.keep.sum())
        iz = self.components.index("z") * n
        return slice(iz, iz + n)

    def at_points(self, shape: np.ndarray) -> np.ndarray:
        """A shape's vertical part at every sensor, unit norm (NaN where not measured).

        Parameters
        ----------
        shape : ndarray, shape (ch,)
            A mode's shape over the channels (:meth:`channels`).

        Returns
        -------
        ndarray, shape (point,)
        """
        out = np.full(len(self.keep), np.nan)
        z = shape[self.vertical_channels]
        out[self.keep] = z / np.linalg.norm(z)
        return out

    def channels(self, by_component) -> np.ndarray:
        """The record's channels: each component's kept sensors, stacked in order.

        Parameters
        ----------
        by_component : sequence of ndarray, shape (time, point)
            One array per component of :attr:`components`, in that order.

        Returns
        -------
        ndarray, shape (time, ch)
            ch = kept sensors × components.
        """
        return np.concatenate([np.asarray(y)[:, self.keep] for y in by_component], axis=1)

    def identify(self, y: np.ndarray):
        """FDD + EFDD of a record's channels (:meth:`channels`) by this estimator.

        Parameters
        ----------
        y : ndarray, shape (time, ch)
            The record.

        Returns
        -------
        list of ModeEstimate
            One per band (with the prior), else every mode found.
        """
        ssi = self.ssi
        if ssi and "block_rows" in ssi:        # a short record: as many rows as it allows
            ssi = {**ssi, "block_rows": max(2, min(int(ssi["block_rows"]), len(y) // 20))}
        return identify_modes(y, self.fs, self.bands, nperseg=self.nperseg,
                              reference_shapes=self.reference_shapes, method=self.method,
                              ssi=ssi)


def records_of(params) -> tuple[int | None, ...]:
    """The records analysed: the first ``modal.first_samples`` samples (the
    paper's Table 4 uses 1200; 0 for none) and the whole record (None).

    Parameters
    ----------
    params : Params
        The case's parameters (``modal.first_samples``).

    Returns
    -------
    tuple of int or None
        ``(n, None)``, or ``(None,)`` when ``n`` is 0.
    """
    n = int(params["modal.first_samples"])
    return (n, None) if n else (None,)


def identify_case(params, folder: str | Path | None = None, *, conversion: str | None = None,
                  components=("z",), write: bool = True) -> xr.Dataset:
    """Stage 05: FDD + EFDD of the sensors' displacement by one conversion (§3.4–3.5).

    Parameters
    ----------
    params : trussnb.io.params.Params
        ``modal.*``: the records (:func:`records_of`), the Welch segment
        length ``nperseg``, the estimator ``method`` ("robust": MAC-tracked,
        gated picking against the nominal FE prior and a bias-corrected EFDD
        on the FSDD spectrum; "classic": the first implementation) and the
        ``conversion`` whose displacements are identified.
    folder : path, optional
        The case folder (default: that of ``params``).
    conversion : str, optional
        Overrides ``modal.conversion`` (e.g. "OPTME_MX" for the evaluation
        of the modal expansion).
    components : sequence of {"z", "x"}
        Displacement components used (the vertical "z" must be one; ("z",
        "x") adds the in-plane longitudinal one).
    write : bool
        Write the result as ``modal_id``.

    Returns
    -------
    xarray.Dataset
        Per record and vertical mode: FDD and EFDD frequency [Hz], EFDD
        damping [1], MAC with the prior, and ``shape`` (record, mode,
        point), the vertical part at the 16 sensors, unit norm (NaN for a
        sensor without a measurement). With ``modal.method: ssi`` also SSI-cov's
        ``frequency_ssi``, ``damping_ssi``, ``mpc_ssi`` (NaN where SSI did not find
        the mode) and the case's estimate ``frequency_estimate``,
        ``damping_estimate`` (SSI's where SSI found the mode, else EFDD's: the one
        the bootstrap's intervals and samples are of, and the twin and the
        detection read, :func:`trussnb.io.conventions.modal_estimate`); a mode SSI
        alone found (EFDD NaN) is bootstrapped and kept.
    """
    folder = folder_of(params, folder)
    m = params.typed(ModalParams)
    conversion = conversion or m.conversion
    n_samples, nperseg, method = records_of(params), m.nperseg, m.method
    disp = open_input(folder, "displacement")
    world = world_of(params)
    if (world.reference_optional and conversion == "proposed"
            and conversion not in disp.conversion.values):
        conversion = "OPTME_INV"      # no geometry optimum: the note of stage 04 says why
    if conversion not in disp.conversion.values:
        raise ValueError(f"no conversion {conversion!r} in {case_file(folder, 'displacement')}; "
                         f"it has {list(disp.conversion.values)}")
    components = tuple(components)
    if "z" not in components:
        raise ValueError(f"components must include the vertical 'z', got {components}")
    if world.finds_every_mode:   # the modes two records show need not be the same: one record
        n_samples = (None,)
    ys = [disp.displacement.sel(conversion=conversion, component=c).values for c in components]
    # a variable-frame-rate video (jitter, dropped frames): onto a uniform clock first
    clock = frame_clock_report(disp.time.values)
    fs = clock["fs"]
    resampled = not clock["uniform"]
    n_pt = ys[0].shape[1]
    keep = np.all([np.isfinite(y).all(0) for y in ys], axis=0)   # sensors measured throughout
    n_keep = int(keep.sum())
    if n_keep < 3:
        raise ValueError(f"{params.case}: only {n_keep} sensors have a measurement")
    # the SPEC truss's FE prior gives bands and shapes; a user's structure has none: every
    # mode the record shows is found (trussnb.method.mode_detection)
    est = Estimator.of_record(fs, nperseg, method, components, keep, world.spec_truss)
    y_all = est.channels(ys)
    if resampled:
        y_all, _ = to_uniform_clock(y_all, disp.time.values, fs)
    labels = ["whole" if n is None or n >= len(y_all) else f"first_{n}" for n in n_samples]
    if len(set(labels)) != len(labels):
        raise ValueError(f"records {n_samples} are not distinct for {len(y_all)} samples")
    rec = [est.identify(y_all[:n]) for n in n_samples]
    if world.finds_every_mode:
        n_seg = max(1, (len(y_all) - nperseg) // (nperseg // 2) + 1)
        if n_seg < 10:
            import warnings

            warnings.warn(f"{params.case}: the record gives {n_seg} Welch segments of {nperseg} "
                          f"samples; the CSD matrix has rank {n_seg} at most, so shapes and "
                          f"close modes are poorly resolved (a record of "
                          f"{10 * nperseg // 2 / fs:.0f} s or more gives 10 segments)",
                          stacklevel=2)
        if not rec[-1]:
            raise ValueError(f"{params.case}: no mode found in the record (its singular "
                             f"values have no peak of a coherent shape); a longer record or "
                             f"more measurement points may show one")
        n_modes = min(len(r) for r in rec)
        rec = [r[:n_modes] for r in rec]

    vertical = est.at_points

    # the other modes the whole record shows: the bootstrap simulates them, and V2's
    # lateral-torsional neighbour tunes the localisation twin's cross frames in stage 06
    # (trussnb.method.cross_frames)
    oth = None
    if world.spec_truss and rec[-1] and (n_samples[-1] is None or n_samples[-1] >= len(y_all)):
        oth = other_modes(y_all, fs, _finite(rec[-1]), nperseg=nperseg, ssi=est.others_ssi)
    # how sure: a parametric bootstrap of each record with the same estimator
    n_boot = m.bootstrap
    unc = [_bootstrap(y_all[:n], est, r, n_boot, m.ci_level, params.seed, vertical,
                      others=oth if k == len(rec) - 1 and oth is not None else True)
           if n_boot and r else None
           for k, (n, r) in enumerate(zip(n_samples, rec))]
    lengths = [len(y_all) if n is None else min(n, len(y_all)) for n in n_samples]
    dims = ("record", "mode")
    ds = xr.Dataset(
        {"frequency_fdd": (dims, [[e.frequency_fdd for e in r] for r in rec],
                           cv.attrs("Hz", "FDD peak frequency")),
         "frequency_efdd": (dims, [[e.frequency_efdd for e in r] for r in rec],
                            cv.attrs("Hz", "EFDD natural frequency")),
         "damping_efdd": (dims, [[e.damping_efdd for e in r] for r in rec],
                          cv.attrs("1", "EFDD damping ratio")),
         "mac_prior": (dims, [[e.mac_reference for e in r] for r in rec],
                       cv.attrs("1", "MAC of the picked shape with the nominal FE prior")),
         "singular_index": (dims, [[e.singular_index for e in r] for r in rec],
                            cv.attrs("1", "singular vector picked (0: the first)")),
         "shape": (("record", "mode", "point"), [[vertical(e.shape) for e in r] for r in rec],
                   cv.attrs("1", "vertical mode shape at the sensors (unit norm)"))},
        coords={"record": ("record", labels, cv.attrs("1", "samples analysed")),
                "n_samples": ("record", lengths, cv.attrs("1", "samples in the record")),
                "mode": ("mode", list(range(1, len(rec[0]) + 1)),
                         cv.attrs("1", "mode found (ascending frequency)"
                                  if world.finds_every_mode else "vertical mode")),
                "point": ("point", disp.point.values, cv.attrs("1", "sensor"))},
        attrs={"conversion": conversion, "nperseg": nperseg, "fs": fs, "method": method,
               "components": ",".join(components), "resampled": int(resampled),
               "frames_dropped": clock["frames_dropped"], "frame_jitter_s": clock["jitter_s"],
               **({"conversion_note": disp.attrs["note"]}
                  if world.reference_optional and "note" in disp.attrs else {})})
    if method == "ssi":          # SSI-cov's estimates beside FDD/EFDD (NaN: not found by SSI)
        ds["frequency_ssi"] = (dims, [[e.frequency_ssi for e in r] for r in rec],
                               cv.attrs("Hz", "SSI-cov natural frequency"))
        ds["damping_ssi"] = (dims, [[e.damping_ssi for e in r] for r in rec],
                             cv.attrs("1", "SSI-cov damping ratio"))
        ds["mpc_ssi"] = (dims, [[e.mpc_ssi for e in r] for r in rec],
                         cv.attrs("1", "modal phase collinearity of the SSI shape"))
        # the case's estimate, the one the bootstrap, the twin and the detection read
        # (trussnb.io.conventions.modal_estimate); the other methods' is EFDD's
        ds["frequency_estimate"] = (dims, [[e.frequency for e in r] for r in rec],
                                    cv.attrs("Hz", f"natural frequency: {_CHOSEN}"))
        ds["damping_estimate"] = (dims, [[e.damping for e in r] for r in rec],
                                  cv.attrs("1", f"damping ratio: {_CHOSEN}"))
    if any(u is not None for u in unc):
        ds = ds.merge(_uncertainty_dataset(unc, ds, n_boot,
                                           "estimate" if method == "ssi" else "EFDD"))
        ds.attrs.update(ci_level=m.ci_level, bootstrap=n_boot,
                        uncertainty="parametric bootstrap of the record "
                                    "(trussnb.method.uncertainty)")
    if oth is not None:
        ds["other_frequency"] = ("other", [o.frequency for o in oth],
                                 cv.attrs("Hz", "EFDD frequency of another mode the record "
                                          "shows (automatic detection)") if method != "ssi"
                                 else cv.attrs("Hz", "frequency of another mode the record "
                                               "shows (SSI-cov)"))
        ds["other_shape"] = (("other", "point"),
                             np.array([vertical(o.shape) for o in oth]).reshape(len(oth), n_pt),
                             cv.attrs("1", "its vertical shape at the sensors (unit norm)"))
        ds = ds.assign_coords(other=("other", np.arange(1, len(oth) + 1),
                                     cv.attrs("1", "other mode (ascending frequency)")))
    if not world.spec_truss:   # a user's structure.yaml, if any: its FE modes paired
        ds = _pair_with_structure(ds, disp, folder)
    if world.finds_every_mode:   # the spectrum the modes were found on (the whole record)
        from trussnb.method.modal_id import svd_spectrum

        f, S, _, _ = svd_spectrum(y_all, fs, nperseg=segment_length(len(y_all), nperseg,
                                                                    warn=False))
        n_sv = min(3, S.shape[1])
        ds["singular_values"] = (("frequency", "singular"), S[:, :n_sv],
                                 cv.attrs("m2/Hz", "singular values of the CSD matrix (whole "
                                          "record)"))
        ds = ds.assign_coords(frequency=("frequency", f, cv.attrs("Hz", "frequency line")),
                              singular=("singular", np.arange(1, n_sv + 1),
                                        cv.attrs("1", "singular value number")))
    if write:
        cv.write_dataset(ds, case_file(folder, "modal_id"), settings=params.to_dict())
        if world.exports_modes:
            from trussnb.stages.export import export_modes

            from trussnb.io.case import read_points

            pts = read_points(case_file(folder, "sensor_points"), require=("label", "X", "Y", "Z"))
            where = {lab: k for k, lab in enumerate(pts.labels)}
            export_modes(ds, disp, folder,
                         xyz=pts.xyz[[where[str(p)] for p in disp.point.values]])
    return ds


def _pair_with_structure(ds: xr.Dataset, disp: xr.Dataset, folder: Path) -> xr.Dataset:
    """A user case with a ``structure.yaml``: each found mode's FE mode — the one of the
    structure's first 40 (nominal, its file's E, G, ρ) that minimises Eq. 13's term of
    one mode, ((f_FE − f) / f)² + (1 − MAC), with MAC between the vertical shapes at
    the measurement points' nodes — its number, frequency and that MAC
    (``mac_prior``). Unchanged without a structure file.

    MAC alone is not enough: at a few points on part of the span two FE modes' shapes
    can be alike (on the field world's quick case the found 26 Hz mode had MAC 0.97
    with the 48 Hz FE mode); the frequency term tells them apart, as it does in the
    twin's objective."""
    from trussnb.io.case import USER_FILES
    from trussnb.model.fe import modal_analysis
    from trussnb.model.structure_file import read_structure

    path = folder / USER_FILES["structure"]
    if not path.exists():
        return ds
    st = read_structure(path)
    fe = modal_analysis(st.fe_model(), n_modes=min(40, int((~st.fixed).sum())), E=st.E,
                        G=st.G, density=st.density)
    nodes = np.asarray(disp.node.values, int)
    on = nodes <= len(st.xyz)                     # points on the structure's nodes
    if on.sum() < 3:
        import warnings

        warnings.warn(f"{int(on.sum())} measurement points name a node of {path}: the modes are "
                      f"not paired with its FE modes (give the points a node column)",
                      stacklevel=2)
    z = fe.shape.sel(dof="uz").values             # (fe mode, node)
    fe_mode = np.zeros(ds.mac_prior.shape, int)
    fe_freq = np.full(ds.mac_prior.shape, np.nan)
    best = np.full(ds.mac_prior.shape, np.nan)
    for r in range(ds.sizes["record"]):
        for k in range(ds.sizes["mode"]):
            phi = ds.shape.values[r, k]
            use = on & np.isfinite(phi)
            if use.sum() < 3:
                continue
            f = cv.modal_estimate(ds).values[r, k]
            if not np.isfinite(f):
                f = ds.frequency_fdd.values[r, k]
            j, m_j = best_match(f, phi[use], fe.frequency.values, z[:, nodes[use] - 1])
            if j is None:                  # no FE mode moves at these points
                continue
            fe_mode[r, k], fe_freq[r, k], best[r, k] = j + 1, fe.frequency.values[j], m_j
    dims = ("record", "mode")
    return ds.assign(
        mac_prior=(dims, best, cv.attrs("1", "MAC with the structure's FE mode most like it")),
        fe_mode=(dims, fe_mode, cv.attrs("1", "that FE mode's number (structure.yaml)")),
        fe_frequency=(dims, fe_freq, cv.attrs("Hz", "that FE mode's frequency (nominal)")))


def _finite(modes):
    """The modes with a frequency (EFDD's, or SSI's where SSI found the mode: those the
    bootstrap models)."""
    return [e for e in modes if np.isfinite(e.frequency)]


def _bootstrap(y, est: Estimator, modes, n_boot, level, seed, vertical, others=True):
    """One record's bootstrap by the estimator ``est``: per mode its uncertainties, and
    the samples of the frequencies, damping ratios and vertical shapes at the points
    (B, K[, point]); ``others`` as :func:`trussnb.method.uncertainty.bootstrap_modes`
    takes them."""
    fs, bands = est.fs, est.bands
    nper = segment_length(len(y), est.nperseg, warn=False)   # the identification has said so
    identify = est.identify
    ok = [k for k, e in enumerate(modes) if np.isfinite(e.frequency)]
    if not ok:
        return None
    use = [modes[k] for k in ok]
    if others is True and est.others_ssi is not None:     # the neighbours SSI separates
        others = other_modes(y, fs, use, nperseg=nper, ssi=est.others_ssi)
    u, smp = bootstrap_modes(y, fs, use, identify, n_boot=n_boot, level=level, nperseg=nper,
                             by_order=bands is not None, seed=seed, return_samples=True,
                             others=others)
    K = len(modes)
    F = np.full((n_boot, K), np.nan)
    Z = np.full((n_boot, K), np.nan)
    n_pt = len(vertical(np.real(modes[0].shape)))
    S = np.full((n_boot, K, n_pt), np.nan)
    for j, k in enumerate(ok):
        F[:, k], Z[:, k] = smp["frequency"][:, j], smp["damping"][:, j]
        ref = vertical(np.real(modes[k].shape))
        for b in range(n_boot):
            if np.isfinite(smp["shape"][b, j]).all():
                v = vertical(smp["shape"][b, j])
                S[b, k] = aligned(v, ref)
    per = {k: u[j] for j, k in enumerate(ok)}
    return per, F, Z, S


def _uncertainty_dataset(unc, ds: xr.Dataset, n_boot: int, of: str) -> xr.Dataset:
    """The bootstrap's results as variables of ``modal_id`` (record, mode[, point]);
    ``of`` names the estimate in their descriptions ("EFDD", or "estimate": SSI's where
    SSI found the mode, else EFDD's)."""
    R, K, P = ds.sizes["record"], ds.sizes["mode"], ds.sizes["point"]
    nan = lambda *s: np.full(s, np.nan)  # noqa: E731
    out = {k: nan(R, K) for k in ("frequency_se", "frequency_bias", "frequency_ci_low",
                                  "frequency_ci_high", "damping_se", "damping_bias",
                                  "damping_ci_low", "damping_ci_high", "n_missed")}
    shape_se, shape_lo, shape_hi = nan(R, K, P), nan(R, K, P), nan(R, K, P)
    fb, zb, sb = nan(R, n_boot, K), nan(R, n_boot, K), nan(R, n_boot, K, P)
    for r, got in enumerate(unc):
        if got is None:
            continue
        per, F, Z, S = got
        fb[r], zb[r], sb[r] = F, Z, S
        for k, u in per.items():
            out["frequency_se"][r, k], out["frequency_bias"][r, k] = u.frequency_se, u.frequency_bias
            out["frequency_ci_low"][r, k], out["frequency_ci_high"][r, k] = u.frequency_ci
            out["damping_se"][r, k], out["damping_bias"][r, k] = u.damping_se, u.damping_bias
            out["damping_ci_low"][r, k], out["damping_ci_high"][r, k] = u.damping_ci
            out["n_missed"][r, k] = u.n_missed
            se, _, (lo, hi) = bias_corrected_interval(S[:, k], ds.shape.values[r, k], u.level)
            shape_se[r, k], shape_lo[r, k], shape_hi[r, k] = se, lo, hi
    dims = ("record", "mode")
    unit = {"frequency": "Hz", "damping": "1"}
    data = {}
    for key, v in out.items():
        q = key.split("_")[0]
        what = key[len(q) + 1:].replace("_", " ")
        data[key] = (dims, v, cv.attrs("1" if key == "n_missed" else unit[q],
                                       "bootstrap records that missed the mode" if
                                       key == "n_missed" else f"{of} {q}: {what} (bootstrap)"))
    pdims = ("record", "mode", "point")
    data.update(
        shape_se=(pdims, shape_se, cv.attrs("1", "vertical shape: standard error (bootstrap)")),
        shape_ci_low=(pdims, shape_lo, cv.attrs("1", "vertical shape: interval low")),
        shape_ci_high=(pdims, shape_hi, cv.attrs("1", "vertical shape: interval high")),
        frequency_boot=(("record", "boot", "mode"), fb,
                        cv.attrs("Hz", f"bootstrap records' {of} frequencies")),
        damping_boot=(("record", "boot", "mode"), zb,
                      cv.attrs("1", f"bootstrap records' {of} damping ratios")),
        shape_boot=(("record", "boot", "mode", "point"), sb,
                    cv.attrs("1", "bootstrap records' vertical shapes (signs aligned)")))
    return xr.Dataset(data, coords={
        "record": ds.record, "mode": ds.mode, "point": ds.point,
        "boot": ("boot", np.arange(n_boot), cv.attrs("1", "bootstrap record"))})


def uncertainty_table(modal: xr.Dataset, record: str | None = None):
    """Each mode's estimates with their bootstrap standard error, bias and interval
    (``modal_id`` of stage 05; the last record by default).

    Parameters
    ----------
    modal : xarray.Dataset
        Stage 05's ``modal_id`` (with its bootstrap).
    record : str, optional
        The record (default: the last).

    Returns
    -------
    pandas.DataFrame
        Per mode: the case's frequency estimate [Hz] (EFDD's, or with
        ``modal.method: ssi`` SSI's where SSI found the mode:
        :func:`trussnb.io.conventions.modal_estimate`), its SE [Hz] and relative SE
        [%], bias [Hz], interval [Hz]; damping [%] with SE and interval [%]; the
        bootstrap records that missed the mode.
    """
    import pandas as pd

    r = modal.isel(record=-1) if record is None else modal.sel(record=record)
    if "frequency_se" not in r:
        raise KeyError("this modal_id has no uncertainty (modal.bootstrap: 0)")
    f, z = cv.modal_estimate(r).values, cv.modal_estimate(r, "damping").values
    name = "estimate" if "frequency_estimate" in r else "EFDD"
    return pd.DataFrame(
        {f"{name} [Hz]": f, "SE [Hz]": r.frequency_se.values,
         "SE [%]": 100 * r.frequency_se.values / f, "bias [Hz]": r.frequency_bias.values,
         "CI low [Hz]": r.frequency_ci_low.values, "CI high [Hz]": r.frequency_ci_high.values,
         "damping [%]": 100 * z, "damping SE [%]": 100 * r.damping_se.values,
         "damping CI low [%]": 100 * r.damping_ci_low.values,
         "damping CI high [%]": 100 * r.damping_ci_high.values,
         "missed": r.n_missed.values.astype(int)},
        index=pd.Index(r.mode.values, name="mode"))
