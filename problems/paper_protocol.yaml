# The paper's gait-generation protocol (Drama & Badri-Sproewitz, Sec. 3.3 "Gait Generation"), as
# closely as its text allows, for tslip-opt's reproduction table (`tslip-opt report`, see
# docs/guide/reproduction.md).
#
# - Model: the ostrich preset (Table 1: m 80 kg, J 10 kg m^2, k 9 kN/m, l0 1 m, r_HC 0.2 m),
#   bilinear damper (Sec. 4.1.1).
# - Speeds 4, 6, 8, 10 m/s; VP radii +-{0, 20, 40, 60} cm (Sec. 3.3). VPA (r > 0) in the body
#   frame, VPB (r <= 0) in the world frame (Sec. 4.2).
# - Mean trunk angle 100 deg over the step (Sec. 3.3). In the body frame that target needs a free
#   variable, the paper's VP angle theta_VP (Eq. 2): without it the VPA problem is overdetermined,
#   so vp_angle_deg is free for the VPA cases; a world-frame VPB keeps its VP vertically below the
#   CoM (theta_VP = -pi) and the trunk angle is free to settle on the target.
# - Duty factor (stance time / step time of the one-leg model; the paper's footnote defines it per
#   stride, but a stride duty above 0.5 is a step duty above 1, double support, which a one-leg
#   model cannot have; we compare the step's): a target on a line from 0.60 at 4 m/s to 0.40 at
#   10 m/s. Why this curve: the paper prints no numbers for its avian band (Fig. 5: fits to
#   Bishop et al. 2018 up to 5 m/s, extended by Gatesy's curve to 8 m/s), only that its simulated
#   gaits lie inside it with 40-60 % decreasing with speed (Sec. 3.3); the line spans exactly that
#   printed range, so it is inside the only band the text gives (0.40-0.60 at 4-8 m/s). At 10 m/s
#   there is no band (neither source reaches it): 0.40 there is the end of the line, not a band.
#   `tslip_opt.reproduction.AVIAN_DUTY_BAND` holds this band and the test checks the curve.
# - Damping free within the paper's printed range, 6 -> 1.5 kN s/m^2 (Sec. 3.3, Fig. 6a), with the
#   lower end widened to 1.0: with 1.5 no gait certified at 10 m/s (run of 2026-12-15, every
#   10 m/s case ended with the damping at 1.5 and IPOPT's infeasibility verdict; duty 0.40 at
#   10 m/s needs about 1.1). The touch-down angle is free near its printed 60 -> 40 deg (35-65 deg;
#   the start follows the line).
# - Take-off: every case is solved once per take-off condition (leg at rest length, CoM apex,
#   vertical GRF zero; the `solver.takeoff` axis), so that the report can list every certified
#   branch and mark the one the objective prefers.
# - Objective: positive hip work per distance (the paper tuned by hand; it names no objective).
base:
  model: {preset: ostrich, damping: 3000}   # the start; free below
  gait:
    speed: 4.0
    duty_factor: {target: 0.6}
    touchdown_angle_deg: 60.0
    trunk_angle_deg: 100.0
  vp: {radius: 0.0, frame: world, mode: exact}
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
    vp.radius: [-0.6, -0.4, -0.2, 0.0, 0.2, 0.4, 0.6]
    solver.takeoff: [leg_length, apex, grf]
overrides:
  - when: {vp.radius: {min: 0.001}}
    set:
      vp.frame: body
      free.vp_angle_deg: {min: -60, max: 60}
output:
  directory: results/paper_protocol
