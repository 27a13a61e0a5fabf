# The user world: a user's own video, points and (optionally) static points and
# lens target; no truth anywhere. Sits between defaults.yaml and the user case's own
# case.yaml (in <outputs>/user/cases/<case>/, made by 'python -m trussnb new-case').
# The synthetic sections (truth, site, excitation, structure, camera, picking) are not read.

modal:
  conversion: proposed     # with reference sensors (or a baseline's optimum); without, Eq. 10
                           # cannot run and stage 05 takes the plain inverse projection (Eq. 4)
  first_samples: 0         # the whole record only (no paper Table 4 record)

compensation:
  readout_s: 0.0           # a global shutter unless the user's case.yaml gives the readout

case:
  baseline: ""             # the first visit whose geometry optimum and twin this one reuses
  seed: 0                  # the GAs' seed (a user case has one seed; seeds.role is not used)

damage:                    # Table 1's damage: not a user's (the structure is as it is)
  member: 0
  reduction: 0.0

camera:                    # the synthetic camera's pose: not read in the user world (the DLT
  yaw_deg: 0.0             # of stage 01 finds the user's camera from the control points)
  pitch_deg: 0.0
  distance_m: 4.0
