# damage09: the paper's Table 1 — damage at captured member 2, E reduced by 0.565
case:
  name: damage09
  seed: 1009

damage:
  member: 2
  reduction: 0.565

camera:                  # this case's capture angle (the paper's Fig. 4)
  yaw_deg: 24.0
  pitch_deg: 6.0
  roll_deg: -0.5
  distance_m: 4.5
  aim_dx_m: 0.12
  aim_dz_m: 0.01
  principal_dx_px: -2.0
  principal_dy_px: 9.0
