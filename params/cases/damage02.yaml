# damage02: the paper's Table 1 — damage at captured member 18, E reduced by 0.527
case:
  name: damage02
  seed: 1002

damage:
  member: 18
  reduction: 0.527

camera:                  # this case's capture angle (the paper's Fig. 4)
  yaw_deg: -15.0
  pitch_deg: 3.0
  roll_deg: -0.6
  distance_m: 4.2
  aim_dx_m: -0.05
  aim_dz_m: 0.0
  principal_dx_px: 4.0
  principal_dy_px: 7.0
