# damage01: the paper's Table 1 — damage at captured member 3, E reduced by 0.527
case:
  name: damage01
  seed: 1001

damage:
  member: 3
  reduction: 0.527

camera:                  # this case's capture angle (the paper's Fig. 4)
  yaw_deg: 12.0
  pitch_deg: 8.0
  roll_deg: 0.4
  distance_m: 4.1
  aim_dx_m: 0.05
  aim_dz_m: 0.02
  principal_dx_px: -8.0
  principal_dy_px: 3.0
