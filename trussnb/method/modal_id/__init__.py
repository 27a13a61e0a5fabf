"""Operational modal analysis: FDD, EFDD, MAC and correlation (the paper's §3.4–3.5).

Frequency-domain decomposition (Brincker, Zhang & Andersen 2000): the
cross-spectral density matrix G(f) of the measured channels (Welch, Hann
window) is decomposed by SVD at every frequency, G = U S Uᴴ; near a
well-separated mode the first singular value s₁(f) is the mode's SDOF
auto-spectrum and u₁ its shape. FDD reads the frequency at the peak (one
bin, fs / nperseg) and the shape as the singular vector there.

Beyond the bin, EFDD (Brincker, Ventura & Andersen 2001): the SDOF bell
around the peak is taken back to the time domain by an inverse FFT and the
SDOF correlation function gives the frequency and the damping.

Two pickers and two EFDD variants are kept, and SSI beside them (``method`` of
:func:`identify_modes`):

``"classic"``
    The first implementation: the highest peak of s₁ in the band whose u₁
    reaches a MAC threshold with the FE prior's shape; the bell is the
    lines whose u₁ has MAC ≥ 0.8 with the peak's; the frequency from a line
    through the zero-crossing times of the correlation function.
``"robust"`` (default)
    Made for close modes — the truss's second vertical mode V2 has a
    lateral–torsional neighbour 0.45–0.7 Hz below it, and the third (V3)
    one 2.5 Hz above it (at sensor level nearly V3's shape, MAC 0.996), at
    the Nyquist frequency:

    1. *MAC-tracked spectrum* (:func:`tracked_spectrum`): at each line the
       singular vector among the first ``n_sv`` that best resembles the FE
       prior's vertical shape, and its singular value — where the neighbour
       dominates s₁, the vertical mode is followed into s₂.
    2. *Picking* (:func:`pick_mode`): lines whose tracked vector has MAC <
       ``min_mac`` (0.8) with the prior are gated out, the rest smoothed
       over three lines (¼, ½, ¼: with a few Welch averages the top of a
       lightly damped peak is flat and noisy over 2–3 lines) and the
       highest local maximum wins — a higher neighbour of another shape, or
       its flank, cannot take the pick (the classic MAC ≥ 0.5 test on the
       peaks lets a neighbour with MAC 0.6 through).
    3. *Enhanced spectrum* (:func:`projected_spectrum`, the FSDD of Zhang,
       Wang & Tamura 2010): G(f) projected on the identified shape φ,
       φᴴ G φ. The largest singular value mixes in a neighbour's energy
       (measured: V2 biased by −0.27 % on a 10-minute record); the
       projection keeps only MAC(φ, φ_neighbour) of it.
    4. *Bell* by level: the lines around the peak down to ``level`` (0.2) of
       it, at most ``max_half_width`` × f away — a MAC threshold at the bell
       edges switches lines in and out between two nearly equal records and
       moved EFDD by up to 0.5 %.
    5. *Fit*: a second-order linear prediction (AR(2), Prony) of the SDOF
       correlation function gives the discrete pole z = exp(λ Δt), hence
       f and ζ exactly for a damped cosine even at two samples per period
       (the zero-crossing line is off by −1.1 % at 57 Hz sampled at 120 Hz).
    6. *Bias correction* (:func:`sdof_model_spectrum`): the same bell and
       fit are applied to the expected Welch spectrum of an SDOF with the
       current (f, ζ); the difference from the record's estimate is added and
       the step repeated. This removes the bias of truncating the bell
       (−0.7 % for V3, whose bell meets the Nyquist frequency and folds)
       and of the window.

``"ssi"``
    Covariance-driven stochastic subspace identification beside FDD/EFDD
    (Peeters & De Roeck 1999; :func:`ssi_cov`, module ``_ssi``): the poles of
    every model order, the stable physical ones clustered into modes. Without
    bands its modes are reported (two modes one spectral line apart are two
    clusters), each with its EFDD estimate as the cross-check; with bands each
    band's robust pick carries the SSI estimate of the band's SSI mode.

MAC (Pastor et al. 2012) and the correlation coefficient of Eq. 12.
"""
from __future__ import annotations

# One private module per step; this __init__ is the API. The private modules call
# welch_csd, svd_spectrum and efdd through this package (``_pkg.efdd``), so that a
# patch of ``trussnb.method.modal_id.efdd`` takes effect where they are called.
from trussnb.method.modal_basics import ModalIDError, _check, mac  # noqa: F401  (_check)
from trussnb.method.modal_id._efdd import efdd, projected_spectrum, sdof_model_spectrum
from trussnb.method.modal_id._identify import METHODS, ModeEstimate, identify_modes
from trussnb.method.modal_id._picking import pick_mode, pick_peak, tracked_spectrum
from trussnb.method.modal_id._shapes import correlation_coefficient
from trussnb.method.modal_id._ssi import (SSIMode, SSIPoles, SSIResult, cluster_modes,
                                          ssi_cov, ssi_poles)
from trussnb.method.modal_id._spectra import (MIN_SEGMENT, cross_spectral_matrix, fdd,
                                              segment_length, svd_spectrum, welch_csd)

__all__ = ["ModalIDError", "cross_spectral_matrix", "welch_csd", "fdd", "svd_spectrum",
           "segment_length", "MIN_SEGMENT",
           "tracked_spectrum", "pick_peak", "pick_mode", "projected_spectrum",
           "sdof_model_spectrum", "efdd", "mac", "correlation_coefficient", "ModeEstimate",
           "identify_modes", "METHODS", "ssi_poles", "cluster_modes", "ssi_cov", "SSIPoles",
           "SSIMode", "SSIResult"]
