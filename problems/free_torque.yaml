# The free-torque reference for the paper's grid: each case of problems/paper_sweep.yaml with the
# VP focus released (vp.mode: free). The hip torque is the case's exact VP torque plus a free,
# piecewise-linear correction, and the gait has exactly the VP gait's constraints (duty factor,
# damping and touch-down angle free, the touch-down pitch held in the world frame), so each free
# solve starts from the VP gait of its design and can only improve on it. Per speed, the best
# free-torque gait bounds every VP design of the grid; rank the designs against it with
#   tslip-opt compare results/paper_sweep results/free_torque --objective positive_hip_work --by gait.speed
base:
  model: {preset: ostrich}
  gait:
    speed: 4.0
    duty_factor: {target: 0.5}
  vp: {radius: 0.0, frame: body, mode: free}
  free:
    damping: {min: 0, max: 20000}
    touchdown_angle_deg: {min: 20, max: 85}
  objective:
    - {name: positive_hip_work, weight: 1}
grid:
  product:
    gait.speed: [4.0, 6.0, 8.0, 10.0]
    vp.radius: [-0.6, -0.4, -0.2, 0.0, 0.2, 0.4, 0.6]
overrides:
  - when: {vp.radius: {max: 0.0}}
    set: {vp.frame: world}
output:
  directory: results/free_torque
