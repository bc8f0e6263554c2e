# Controlled experiment for the reproduction table (docs/guide/reproduction.md): the paper's VP
# angle (Eq. 2, Sec. 3.3). It places the VPA in the body frame with theta_VP = -theta_C; with the
# printed r_FV = r_FC + r_VP [-sin(theta_C + theta_VP), cos(theta_C + theta_VP)] and the
# instantaneous trunk angle theta_C, that puts the VP vertically above the CoM whatever the pitch:
# a world-frame VP. (Its world-frame VPB, theta_VP = -pi, would by the same formula turn with the
# trunk and point forward at theta_C = 100 deg, which contradicts the text: a typo.) Here the VPA
# is in the world frame, everything else as in paper_protocol.yaml (the mean trunk angle needs
# no free VP angle in the world frame). Question: which reading gives the paper's VPA numbers
# (trunk excursion about 2 deg, pitch rate up to 13 deg/s, Sec. 4.2)?
base:
  model: {preset: ostrich, damping: 3000}   # the start; free below
  gait:
    speed: 4.0
    duty_factor: {target: 0.6}
    touchdown_angle_deg: 60.0
    trunk_angle_deg: 100.0
  vp: {radius: 0.4, frame: world, mode: exact}
  free:
    damping: {min: 1000, max: 6000}
    touchdown_angle_deg: {min: 35, max: 65}
  objective:
    - {name: positive_hip_work, weight: 1}
  analysis: {stability: false}
grid:
  zip:
    gait.speed: [4.0, 6.0, 8.0, 10.0]
    gait.duty_factor.target: [0.6, 0.5333, 0.4667, 0.4]
    gait.touchdown_angle_deg: [60.0, 53.33, 46.67, 40.0]
  product:
    vp.radius: [0.2, 0.4, 0.6]
    solver.takeoff: [leg_length, apex, grf]
output:
  directory: results/paper_protocol_vpa_world
