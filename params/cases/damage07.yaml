# damage07: the paper's Table 1 — damage at captured member 5, E reduced by 0.67
case:
  name: damage07
  seed: 1007

damage:
  member: 5
  reduction: 0.67

camera:                  # this case's capture angle (the paper's Fig. 4)
  yaw_deg: 16.0
  pitch_deg: 14.0
  roll_deg: 0.6
  distance_m: 4.2
  aim_dx_m: 0.06
  aim_dz_m: 0.05
  principal_dx_px: -9.0
  principal_dy_px: 1.0
