# damage04: the paper's Table 1 — damage at captured member 16, E reduced by 0.725
case:
  name: damage04
  seed: 1004

damage:
  member: 16
  reduction: 0.725

camera:                  # this case's capture angle (the paper's Fig. 4)
  yaw_deg: -22.0
  pitch_deg: 10.0
  roll_deg: -0.3
  distance_m: 4.4
  aim_dx_m: -0.1
  aim_dz_m: 0.03
  principal_dx_px: 10.0
  principal_dy_px: 2.0
