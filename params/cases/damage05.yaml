# damage05: the paper's Table 1 — damage at captured member 11, E reduced by 0.6
case:
  name: damage05
  seed: 1005

damage:
  member: 11
  reduction: 0.6

camera:                  # this case's capture angle (the paper's Fig. 4)
  yaw_deg: 6.0
  pitch_deg: 12.0
  roll_deg: 0.2
  distance_m: 3.9
  aim_dx_m: 0.02
  aim_dz_m: 0.04
  principal_dx_px: -5.0
  principal_dy_px: -8.0
