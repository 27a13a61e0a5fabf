# The field world: the same 11 cases, the same camera pose per case, but
# - the truth from an independent engine (OpenSeesPy: a richer model than the pipeline's,
#   integrated by Newmark under loads that reach above the video's Nyquist frequency),
# - the camera effects of a real site, and
# - the undamaged case's reference from three contact sensors with their own noise and clock.
# Sits between defaults.yaml and the case files. Every value's source: docs/field_world.md.
# FROZEN: the site compensations and the tracking may not change these to reach their
# targets (a change is made on its own, and every field number is re-measured).

world:
  seed_offset: 20000     # field seeds never coincide with the paper world's

truth:
  engine: opensees

excitation:
  band_hz: 150.0         # ambient forces above the 60 Hz Nyquist: aliasing exists

video:
  codec: h264            # inter-frame compression, as a phone or action camera records
  bitrate_mbps: 0.0      # 0: scaled from a phone's 1080p bitrate (trussnb.io.video.h264_bitrate)

site:
  ego_motion: true
  ego_jitter_rms_rad: 3.0e-5   # tripod rotation jitter, wind-driven (docs/field_world.md)
  ego_drift_rad_per_s: 2.0e-6  # slow drift (thermal, tripod settling; plus a random walk)
  lens: standard               # a standard lens; 'action' for an action camera
  readout_s: 0.006             # rolling shutter: a phone sensor's readout at 120 fps
  rs_bands: 24                 # measured band error < 0.01 px (tests/unit/synth/test_field_render.py)
  exposure_s: 0.002            # 1/500 s, daylight
  exposure_samples: 3
  frame_jitter_s: 0.0005       # variable-frame-rate phone video
  frame_drop_rate: 0.002
  illumination: true
  noise: emva
  surface: painted
  markers: false
  background: site

reference:
  kind: lvdt                   # three vertical LVDTs under the near bottom chord
  stations: "4,7,10"
  rate_hz: 500.0
  noise: 5.0e-6                # m RMS
  clock_offset_s: 0.012        # within the 20 ms of an unsynchronised logger
  clock_drift_ppm: 20.0

# What the user tells the pipeline about their camera (not the world: the pipeline's input,
# not the world's truth). The phone's readout time, as its data sheet or a one-off measurement gives it
# (trussnb.method.timing's docstring says how to measure it).
compensation:
  readout_s: 0.006
