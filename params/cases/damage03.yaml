# damage03: the paper's Table 1 — damage at captured member 6, E reduced by 0.425
case:
  name: damage03
  seed: 1003

damage:
  member: 6
  reduction: 0.425

camera:                  # this case's capture angle (the paper's Fig. 4)
  yaw_deg: 20.0
  pitch_deg: -4.0
  roll_deg: 0.8
  distance_m: 4.3
  aim_dx_m: 0.1
  aim_dz_m: -0.02
  principal_dx_px: -3.0
  principal_dy_px: -6.0
