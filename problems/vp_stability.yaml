# Where do VP gaits change stability along the VP radius (issue 19, q2)? The body-frame VPA at
# 8 m/s, duty factor 0.5, damping and touch-down angle free, from r_VP = +0.30 m down to the
# r_VP = 0 switch point:
#   tslip-opt continue problems/vp_stability.yaml
# stable below about 0.2 m, it loses stability by a period doubling (a multiplier through -1) at
# r_VP = +0.248016 m. All speeds, VPB too: python benchmarks/vpb_limit.py.
model: {preset: ostrich}
gait:
  speed: 8.0
  duty_factor: {target: 0.5}
vp: {radius: 0.3, frame: body}
free:
  damping: {min: 0, max: 20000}
  touchdown_angle_deg: {min: 20, max: 85}
continuation:
  parameter: vp.radius
  directions: down
  step: 0.02
  max_points: 30
