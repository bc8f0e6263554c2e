# Controlled experiment for the reproduction table (docs/guide/reproduction.md): the paper tuned
# the damping and the touch-down angle and read the duty factor off its gaits (Sec. 3.3), so here
# the damping is held at the paper's printed values and the duty factor is free. The paper prints
# only the ends, 6 kN s/m^2 at 4 m/s and 1.5 at 10 m/s (Sec. 3.3, Fig. 6a): the values between
# follow the straight line (6, 4.5, 3, 1.5). VP radii +-40 cm (the paper's example cases, Figs. 3,
# 9, 10), VPA in the body frame with the VP angle free for the mean trunk angle of 100 deg, VPB in
# the world frame; every take-off condition is tried (the `solver.takeoff` axis). Question: with
# the paper's damping, which take-off branch exists, and what duty factor and hip CoT come out?
base:
  model: {preset: ostrich, damping: 6000}
  gait:
    speed: 4.0
    duty_factor: {min: 0.3, max: 0.9}
    touchdown_angle_deg: 60.0
    trunk_angle_deg: 100.0
  vp: {radius: 0.4, frame: body, mode: exact}
  free:
    touchdown_angle_deg: {min: 35, max: 65}
    vp_angle_deg: {min: -60, max: 60}
  objective:
    - {name: positive_hip_work, weight: 1}
  analysis: {stability: false}
grid:
  zip:
    gait.speed: [4.0, 6.0, 8.0, 10.0]
    model.damping: [6000.0, 4500.0, 3000.0, 1500.0]
    gait.touchdown_angle_deg: [60.0, 53.33, 46.67, 40.0]
  product:
    vp.radius: [-0.4, 0.4]
    solver.takeoff: [leg_length, apex, grf]
overrides:
  - when: {vp.radius: {max: 0.0}}
    set: {vp.frame: world, free.vp_angle_deg: null}
output:
  directory: results/paper_protocol_damping_fixed
