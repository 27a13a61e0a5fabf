# damage10: the paper's Table 1 — damage at captured member 12, E reduced by 0.62
case:
  name: damage10
  seed: 1010

damage:
  member: 12
  reduction: 0.62

camera:                  # this case's capture angle (the paper's Fig. 4)
  yaw_deg: -4.0
  pitch_deg: -12.0
  roll_deg: 0.3
  distance_m: 3.9
  aim_dx_m: 0.0
  aim_dz_m: -0.04
  principal_dx_px: 5.0
  principal_dy_px: -5.0

full:
  evaluation:            # the long truth-only record of notebook 05
    long_record_s: 600.0
