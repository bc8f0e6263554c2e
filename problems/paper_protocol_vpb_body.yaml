# Controlled experiment for the reproduction table (docs/guide/reproduction.md): the paper says a
# VPB defined in the body frame has no steady state (Sec. 4.2, Fig. 4: nothing stops an upward
# pitching trunk) and therefore puts the VPB in the world frame. Here the VPB stays in the body
# frame (VP vertically below the CoM in the nominal pose, theta_VP = -theta_C of Eq. 2 with the
# nominal angle), with the protocol's duty factor line, damping and touch-down angle free. A
# certified gait here is a periodic gait; its orbital stability is computed (the paper's argument
# is about recovering from perturbations, i.e. stability, not existence).
base:
  model: {preset: ostrich, damping: 3000}
  gait:
    speed: 4.0
    duty_factor: {target: 0.6}
    touchdown_angle_deg: 60.0
  vp: {radius: -0.4, frame: body, mode: exact}
  free:
    damping: {min: 1000, max: 6000}
    touchdown_angle_deg: {min: 35, max: 65}
  objective:
    - {name: positive_hip_work, weight: 1}
  analysis: {stability: true}
grid:
  zip:
    gait.speed: [4.0, 6.0, 8.0, 10.0]
    gait.duty_factor.target: [0.6, 0.5333, 0.4667, 0.4]
    gait.touchdown_angle_deg: [60.0, 53.33, 46.67, 40.0]
  product:
    vp.radius: [-0.2, -0.4]
output:
  directory: results/paper_protocol_vpb_body
