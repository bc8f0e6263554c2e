# VPB (world frame) at 10 m/s, duty factor 0.5, damping (<= 20 kN s/m^2) and touch-down angle
# free: the start of the continuation in the VP radius (square NLP: nothing left to optimise).
#   tslip-opt continue problems/vpb_10ms_radius.yaml --parameter vp.radius --to -0.9 --step 0.02
# goes down from -0.40 m, turns at a fold (-0.4273 m, take-off by GRF), meets the leg-length
# guard at take-off (a corner, -0.4143 m) and goes on with it to a second fold (-0.4412 m) and a
# second corner (-0.4287 m) back to the GRF guard (README, "Continuation").
model: {preset: ostrich}
gait:
  speed: 10.0
  duty_factor: {target: 0.5}
vp: {radius: -0.4, frame: world}
free:
  damping: {min: 0, max: 20000}
  touchdown_angle_deg: {min: 20, max: 85}
