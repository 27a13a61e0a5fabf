# Shared defaults for every case. Case files (cases/<case>.yaml) override any
# key; the `quick` and `full` sections override for that profile only.
# Units: SI (m, s, kg, Pa) unless the key says otherwise. Keys and allowed
# ranges: trussnb/params.py (SCHEMA).

case:                    # name and seed: each case's file (cases/<case>.yaml, a user case's case.yaml)
  baseline: ""           # a user case's first (undamaged) visit, reused by later ones; '': none

world:                   # the synthetic world: paper | field; the field world's
  name: paper            # settings are params/worlds/field.yaml, over these defaults
  seed_offset: 0

seeds:                   # tune seeds for every choice made by looking at the truth, report
  role: report           # seeds for every reported number (the report says which it shows)
  tune_offset: 0         # tune = case.seed + world offset: the seeds every choice made before
  report_offset: 10000   #   the split looked at; report = case.seed + world offset + 10000
  replicate: 0           # more tune seeds: + 100 × replicate

truth:
  engine: modal          # the paper world's truth: modal superposition of trussnb's FE

site:                    # a real site's camera effects: all off in the paper world (its PBGM);
  ego_motion: false      # the field world's values and their sources: params/worlds/field.yaml
  ego_jitter_rms_rad: 0.0
  ego_drift_rad_per_s: 0.0
  lens: none
  readout_s: 0.0
  rs_bands: 1
  exposure_s: 0.0
  exposure_samples: 1
  frame_jitter_s: 0.0
  frame_drop_rate: 0.0
  illumination: false
  noise: gaussian
  surface: speckle
  markers: false
  background: blurred

reference:               # the paper world: the exact sensor displacements, as in the paper
  kind: exact
  stations: "4,7,10"
  rate_hz: 500.0
  noise: 0.0
  clock_offset_s: 0.0
  clock_drift_ppm: 0.0

structure:               # as built / nominal, one factor per direction (SPEC §1)
  as_built_longitudinal: 0.998
  as_built_lateral: 0.96
  as_built_vertical: 1.03

material:                # the paper's values (effective parameters; G > E)
  youngs_modulus: 18.5e9
  shear_modulus: 79.3e9
  density: 8000.0

fe:
  n_modes: 40

excitation:              # ambient response (SPEC §2)
  damping_min: 0.01
  damping_max: 0.02
  band_hz: 58.0
  rms_vertical_m: 1.0e-3
  lateral_ratio: 0.4
  substeps: 8
  max_mode_hz: 150.0

video:                   # SPEC §3
  fps: 120.0
  codec: mjpg
  bitrate_mbps: 0.0     # H.264 only; 0 = scaled from a phone's bitrate
  file: ""              # "" = the rendered PBGM video; or your own video of the scene
  allow_short: false    # a video with fewer frames than its container declares stops stage 03
  noise_sigma: 1.5

camera:
  roll_deg: 0.0
  focal_ratio: 1.08
  aim_dx_m: 0.0
  aim_dz_m: 0.0
  principal_dx_px: 0.0
  principal_dy_px: 0.0
  margin: 0.04

picking:
  click_sigma_px: 2.0

calibration:             # GA refinement of the picked points (Eq. 5)
  ga_pop_size: 200
  ga_generations: 150
  ga_crossover: 0.8
  ga_bound_px: 10.0

tracking:                # §2.2; sizes in px of a 1920-wide image (scaled to the video)
  roi_size_px: 41.0
  detector: ME
  max_features: 60
  quality_level: 0.01
  min_distance_px: 3.0
  win_size_px: 11.0     # small windows see less of the background (measured: 0.022 vs 0.030 px at 21)
  levels: 2
  fb_max_px: 0.3
  rmse_filter: true
  rmse_two_sided: false
  svd_filter: true
  svd_min: 0.95
  static_filter: true   # drop features that do not move with their point (letterbox, background)
  redetect: true        # new features where a point lost most of its own, joined on the overlap
  weighted: false       # inverse-variance weighted mean of a point's features (the plain mean: the paper's)
  dic_shape: translation   # DIC subsets translate (affine: 0.032 against 0.018 px on real textures, benchmarks/bench_textures.py)
  rotation_correction: false   # divide by Eq. 1's out-of-plane rotation factor
  member_mask: false     # features only on the tubes at each sensor's node (the calibration and the drawing)
  mask_margin_px: 1.5    # the tubes' silhouettes shrunk by this (a pixel's half diagonal, the blur)
  mask_align_px: 4.5     # the mask moved onto the first frame's tube edges by at most this

compensation:            # measuring on a site; each switchable (the ablation)
  camera_motion: true    # with the case's fixed_points.csv (none: nothing is done)
  camera_model: translation   # chosen on tune seeds (docs/site_measurement.md)
  readout_s: 0.0         # the camera's rolling-shutter readout [s]; 0: a global shutter
  distortion: target     # the lens: from lens_target.avi when the case has one
  reference_clock: fit   # the reference's clock offset and drift, found before Eq. 10
  frame_stamps: true     # the frames' own stamps (a phone's variable frame rate)

conversion:              # Eq. 10-11 GA (on the undamaged case, then frozen)
  ga_pop_size: 40
  ga_generations: 60
  n_int_max: 30000
  expansion_modes: 0     # modal expansion (OPTME_MX): 0 = the nominal modes below fs/2

modal:                   # modal identification (notebook 05)
  conversion: proposed
  method: robust         # robust | classic | ssi (SSI-cov beside FDD/EFDD: close modes)
  nperseg: 512           # Welch segment (the paper's Table 4)
  first_samples: 1200    # the paper's Table 4 record, besides the whole one
  bootstrap: 100         # records of each mode's parametric bootstrap (uncertainty); 0: none
  ci_level: 0.9          # the intervals' nominal level

twin:                    # Eq. 13 (notebook 06)
  tolerance: 0.01
  pair_min_mac: 0.8      # a user case's modes in Eq. 13: MAC with their structure FE mode

detection:               # is there damage: a case's modes against the undamaged case's (06)
  alpha: 0.05            # the test's level: its false-alarm rate
  frequency_allowance: 0.0   # a relative fall not counted as damage (0.0015: +-10 degC of steel)
                         # set it when visits differ in temperature: without it 8 of 60
                         # undamaged field-world pairs 10 degC apart alarmed (6 of 60 with it)
  use_shapes: false      # the MAC deficits too: off, their bootstrap null is far too narrow
                         # for camera records (29 of 29 undamaged rendered pairs alarmed)

localisation:            # where: every member screened for one stiffness loss (06)
  level: 0.9             # the reduction's interval; members within it cannot be told apart
  n_refine: 5            # best screened members re-solved exactly
  use_shapes: true       # the shape changes too: without them two frequencies cannot tell
                         # members apart (their standard errors are too small on camera records)
  min_shape_gap: 0.10    # a mode's shape changes are left out if the twin has another mode
                         # (one the sensors see) within 10 % of it: a loss mixes the two by
                         # an amount the twin's untuned neighbour gets wrong
                         # (trussnb.method.localisation)

evaluation:              # against the truth, after the fact
  long_record_s: 0.0     # notebook 05's truth-only long record (the full undamaged and damage10: 600)

quick:                   # for tests and nbval: small frames, 2 s, a small GA
  video:
    width: 640
    height: 360
    duration_s: 2.0
  calibration:
    ga_pop_size: 40
    ga_generations: 25
  conversion:
    ga_pop_size: 8
    ga_generations: 4
  tracking:              # 3x smaller images: motion ~0.15 px, so wider LK windows, a
    win_size_px: 31.0    # looser forward-backward check and SVD threshold keep every
    fb_max_px: 0.5       # sensor measured (measured: 0-1 of 16 sensors lost, against
    svd_min: 0.7         # up to 11 with the full-profile settings)
  modal:                 # 240 samples: shorter segments, the whole record only
    nperseg: 128
    first_samples: 0
    bootstrap: 40

full:                    # the reproduction (the paper's settings)
  video:
    width: 1920
    height: 1080
    duration_s: 12.0
