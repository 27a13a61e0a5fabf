# undamaged: the paper's Table 1 — damage at captured member -, E reduced by 0.0
case:
  name: undamaged
  seed: 1000

damage:
  member: 0
  reduction: 0.0

camera:                  # this case's capture angle (the paper's Fig. 4)
  yaw_deg: 0.0
  pitch_deg: 5.0
  roll_deg: 0.0
  distance_m: 4.0
  aim_dx_m: 0.0
  aim_dz_m: 0.0
  principal_dx_px: 6.0
  principal_dy_px: -4.0

full:
  evaluation:            # the long truth-only record of notebook 05
    long_record_s: 600.0
