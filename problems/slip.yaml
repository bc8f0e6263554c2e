# The pure-SLIP limit of the TSLIP: the hip at the CoM, the VP at the CoM (so the exact VP hip
# torque is zero), no damping. The gait is then a fixed point of the SLIP's apex return map
# (mass 80 kg, k 9 kN/m, l0 1 m, 5 m/s, touch-down angle 55 deg fixed, duty factor free). Energy
# and the pitch rate are conserved, so the NLP drops the periodicity rows they make redundant,
# and the stability analysis excludes the three structural unit multipliers (energy, pitch and
# pitch rate): one multiplier is left, that of the SLIP's own apex map.
model:
  preset: ostrich
  hip_to_com: 0.0
  damping: 0.0
gait:
  speed: 5.0
  duty_factor: null
  touchdown_angle_deg: 55.0
vp: {radius: 0.0, frame: body}
free: {}
