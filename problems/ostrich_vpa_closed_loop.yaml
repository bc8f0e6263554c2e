# As ostrich_vpa (4 m/s, VPA +0.4 m, body frame), with the touch-down leg angle set at each
# apex from the apex speed, height and trunk angle (docs/guide/closed-loop.md). The gait is the
# same; its gains are designed by the solve to minimise the closed-loop spectral radius
# (open loop about 1.86; `stability.closed_loop` in solution.json). Then try
#   tslip-opt perturb results/ostrich_vpa_closed_loop --ground-step -0.01
model:
  preset: ostrich
gait:
  speed: 4.0                 # m/s
  duty_factor: {target: 0.5}
vp:
  radius: 0.4                # m, > 0: above the CoM (VPA)
  frame: body
free:
  damping: {min: 0, max: 20000}            # N s/m^2 (bilinear damper)
  touchdown_angle_deg: {min: 20, max: 85}  # deg from the ground behind the foot
objective:
  - {name: positive_hip_work, weight: 1}
control:
  k_speed: free              # deg of leg angle per m/s of apex speed error (Raibert)
  k_height: free             # deg per m of apex height error (above the local ground)
  k_trunk: free              # deg per deg of apex trunk-angle error (the paper's trunk term)
