# Ostrich (Drama & Badri-Sproewitz preset) running at 4 m/s with a virtual point 40 cm above
# the CoM, fixed in the trunk (body frame). Damping and touch-down angle are free; the duty
# factor is held at 0.5, which leaves no freedom: the objective only ranks ties.
model:
  preset: ostrich
gait:
  speed: 4.0                 # m/s
  duty_factor: {target: 0.5}
vp:
  radius: 0.4                # m, > 0: above the CoM (VPA)
  frame: body
free:
  damping: {min: 0, max: 20000}            # N s/m^2 (bilinear damper)
  touchdown_angle_deg: {min: 20, max: 85}  # deg from the ground behind the foot
objective:
  - {name: positive_hip_work, weight: 1}
