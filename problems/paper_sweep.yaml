# The paper's grid (Drama & Badri-Sproewitz): ostrich at 4, 6, 8, 10 m/s with VP radius
# -60 cm ... +60 cm. VPA (r > 0) in the body frame, VPB (r <= 0) in the world frame, as in the
# paper. Duty factor 0.5; damping and touch-down angle free. 28 cases.
base:
  model: {preset: ostrich}
  gait:
    speed: 4.0
    duty_factor: {target: 0.5}
  vp: {radius: 0.0, frame: body, mode: exact}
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
  directory: results/paper_sweep
