# An upright human runner (preset `human`, see README for its sources) at 4 m/s with a virtual
# point 20 cm above the CoM in the world frame, as reported from human running GRFs.
# Damping and touch-down angle free, duty factor 0.4.
model:
  preset: human
gait:
  speed: 4.0
  duty_factor: {target: 0.4}
  touchdown_angle_deg: 65
vp:
  radius: 0.2
  frame: world
free:
  damping: {min: 0, max: 20000}
  touchdown_angle_deg: {min: 40, max: 85}
objective:
  - {name: positive_hip_work, weight: 1}
