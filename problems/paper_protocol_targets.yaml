# Controlled experiment for the reproduction table (docs/guide/reproduction.md): can the paper's
# printed ranges hold at once? The damping is held at the paper's values (6, 4.5, 3, 1.5
# kN s/m^2 at 4-10 m/s: its printed ends joined by a line, Sec. 3.3, Fig. 7a) and a
# target-least-squares objective fits the duty factor to the protocol's line (0.60 -> 0.40,
# inside the printed 40-60 % band, see paper_protocol.yaml) and the touch-down angle to the
# printed 60 -> 40 deg (Sec. 3.3, Fig. 7b) jointly, both free; every take-off condition is tried.
# The residual of each target is the distance of the certified gait from it (summary columns
# metrics.duty_factor and metrics.touchdown_leg_angle_deg against the targets here).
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
    - name: target_least_squares
      targets: {duty_factor: 0.6, touchdown_angle_deg: 60.0}
  analysis: {stability: false}
grid:
  zip:
    gait.speed: [4.0, 6.0, 8.0, 10.0]
    model.damping: [6000.0, 4500.0, 3000.0, 1500.0]
    gait.touchdown_angle_deg: [60.0, 53.33, 46.67, 40.0]
    objective:
      - [{name: target_least_squares, targets: {duty_factor: 0.6, touchdown_angle_deg: 60.0}}]
      - [{name: target_least_squares, targets: {duty_factor: 0.5333, touchdown_angle_deg: 53.33}}]
      - [{name: target_least_squares, targets: {duty_factor: 0.4667, touchdown_angle_deg: 46.67}}]
      - [{name: target_least_squares, targets: {duty_factor: 0.4, touchdown_angle_deg: 40.0}}]
  product:
    vp.radius: [-0.4, 0.4]
    solver.takeoff: [leg_length, apex, grf]
overrides:
  - when: {vp.radius: {max: 0.0}}
    set: {vp.frame: world, free.vp_angle_deg: null}
output:
  directory: results/paper_protocol_targets
