# Where do VPB gaits end (issue 19, q1)? VPB (world frame) at 6 m/s, duty factor 0.5, damping
# (<= 20 kN s/m^2) and touch-down angle free (square NLP), continued down in the VP radius from
# -0.40 m by its `continuation:` section:
#   tslip-opt continue problems/vpb_limit.yaml
# folds at r_VP = -0.438895 m. The curve of these folds along the speed (the family's existence
# boundary in the speed-radius plane):
#   tslip-opt continue problems/vpb_limit.yaml --fold-in gait.speed --from 6 --to 10 --fold-step 0.5
# All speeds: python benchmarks/vpb_limit.py (benchmarks/results/vpb_limit.md).
model: {preset: ostrich}
gait:
  speed: 6.0
  duty_factor: {target: 0.5}
vp: {radius: -0.4, frame: world}
free:
  damping: {min: 0, max: 20000}
  touchdown_angle_deg: {min: 20, max: 85}
continuation:
  parameter: vp.radius
  directions: down
  step: 0.02
  max_points: 40
