# Ostrich at 6 m/s with a virtual point 40 cm below the CoM that stays vertically below it
# (world frame, the paper's choice for VPB). Damping and touch-down angle free, duty 0.5.
model:
  preset: ostrich
gait:
  speed: 6.0                 # m/s
  duty_factor: {target: 0.5}
vp:
  radius: -0.4               # m, < 0: below the CoM (VPB)
  frame: world
free:
  damping: {min: 0, max: 20000}
  touchdown_angle_deg: {min: 20, max: 85}
objective:
  - {name: positive_hip_work, weight: 1}
