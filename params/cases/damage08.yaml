# damage08: the paper's Table 1 — damage at captured member 9, E reduced by 0.48
case:
  name: damage08
  seed: 1008

damage:
  member: 9
  reduction: 0.48

camera:                  # this case's capture angle (the paper's Fig. 4)
  yaw_deg: -18.0
  pitch_deg: -2.0
  roll_deg: 1.0
  distance_m: 4.3
  aim_dx_m: -0.08
  aim_dz_m: 0.0
  principal_dx_px: 2.0
  principal_dy_px: -3.0
