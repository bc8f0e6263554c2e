# The paper's argument for the bilinear damper: the same ostrich gait as ostrich_vpa.yaml with a
# linear leg damper F = -c ldot. Compare `metrics.damper_force_touchdown_N` of the two solutions:
# the linear damper pulls on the foot at the instant of touch-down (leg at rest length), the
# bilinear one F = -c (l0 - l) ldot does not.
model:
  preset: ostrich
  damper: linear
gait:
  speed: 4.0
  duty_factor: {target: 0.5}
vp:
  radius: 0.4
  frame: body
free:
  damping: {min: 0, max: 20000}            # N s/m (linear damper)
  touchdown_angle_deg: {min: 20, max: 85}
objective:
  - {name: positive_hip_work, weight: 1}
