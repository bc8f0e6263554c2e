# Controlled experiment for the reproduction table (docs/guide/reproduction.md): the protocol of
# paper_protocol.yaml (duty factor 0.60 -> 0.40, mean trunk angle 100 deg, VPA body frame with the
# VP angle free, VPB world frame, every take-off condition) with a linear leg damper
# F = -c ldot instead of the paper's bilinear one (Sec. 4.1.1). Question: is the early take-off
# and the hip CoT a consequence of the damper law? The linear damper's c is in N s/m (the bilinear
# c times a deflection of about 0.2 m gives the same force scale: 6 kN s/m^2 ~ 1.2 kN s/m), so
# its bounds are wide.
base:
  model: {preset: ostrich, damper: linear, damping: 600}   # the start; free below
  gait:
    speed: 4.0
    duty_factor: {target: 0.6}
    touchdown_angle_deg: 60.0
    trunk_angle_deg: 100.0
  vp: {radius: 0.4, frame: body, mode: exact}
  free:
    damping: {min: 0, max: 20000}
    touchdown_angle_deg: {min: 35, max: 65}
    vp_angle_deg: {min: -60, max: 60}
  objective:
    - {name: positive_hip_work, weight: 1}
  analysis: {stability: false}
grid:
  zip:
    gait.speed: [4.0, 6.0, 8.0, 10.0]
    gait.duty_factor.target: [0.6, 0.5333, 0.4667, 0.4]
    gait.touchdown_angle_deg: [60.0, 53.33, 46.67, 40.0]
  product:
    vp.radius: [-0.4, 0.4]
    solver.takeoff: [leg_length, apex, grf]
overrides:
  - when: {vp.radius: {max: 0.0}}
    set: {vp.frame: world, free.vp_angle_deg: null}
output:
  directory: results/paper_protocol_linear_damper
