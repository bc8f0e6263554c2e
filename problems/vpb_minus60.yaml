# VPB at -60 cm: the gaits the paper could not find (and that the paper grid's damping bound of
# 20 kN s/m^2 excludes at 4-8 m/s). With the damping free up to 200 kN s/m^2 they exist at every
# speed of the grid, with damping that rises steeply as the speed falls.
base:
  model: {preset: ostrich}
  gait:
    speed: 10.0
    duty_factor: {target: 0.5}
  vp: {radius: -0.6, frame: world, mode: exact}
  free:
    damping: {min: 0, max: 200000}
    touchdown_angle_deg: {min: 20, max: 85}
grid:
  product:
    gait.speed: [4.0, 6.0, 8.0, 10.0]
output:
  directory: results/vpb_minus60
