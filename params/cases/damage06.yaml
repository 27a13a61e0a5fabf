# damage06: the paper's Table 1 — damage at captured member 20, E reduced by 0.88
case:
  name: damage06
  seed: 1006

damage:
  member: 20
  reduction: 0.88

camera:                  # this case's capture angle (the paper's Fig. 4)
  yaw_deg: -8.0
  pitch_deg: -8.0
  roll_deg: -0.9
  distance_m: 4.0
  aim_dx_m: -0.03
  aim_dz_m: -0.03
  principal_dx_px: 7.0
  principal_dy_px: 5.0
