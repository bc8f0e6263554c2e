# Optimal VP placement: per speed, the VP radius is a free design parameter (world frame, both
# sides of the CoM) and the optimiser finds the radius that minimises positive hip work, and
# separately absolute leg work. Compare with the paper's grid:
#   tslip-opt compare results/paper_sweep results/optimal_vp --objective positive_hip_work --by gait.speed
# The sweep report checks the optima against the paper's rules R1-R3.
base:
  model: {preset: ostrich}
  gait:
    speed: 4.0
    duty_factor: {target: 0.5}
  vp: {radius: -0.2, frame: world, mode: exact}
  free:
    damping: {min: 0, max: 20000}
    touchdown_angle_deg: {min: 20, max: 85}
    vp_radius: {min: -0.6, max: 0.6}
grid:
  product:
    gait.speed: [4.0, 6.0, 8.0, 10.0]
    objective:
      - [{name: positive_hip_work, weight: 1}]
      - [{name: absolute_leg_work, weight: 1}]
output:
  directory: results/optimal_vp
