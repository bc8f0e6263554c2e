# A design atlas (issue 22): where gaits exist and what they cost, over 40 speeds (3-12 m/s,
# evenly spaced) x 50 VP radii (-60 ... +60 cm, evenly spaced; r = 0 is not a grid point) =
# 2000 cases of the ostrich. As in paper_sweep.yaml: VPA (r > 0) in the body frame, VPB (r < 0)
# in the world frame; duty factor 0.5; damping and touch-down angle free. One columnar table
# (DIR/table.npz) and per-case files for the certified gaits only; the report draws the maps
# (existence, cost of transport, peak GRF, stability). The stability analysis is on (the map
# needs it); add `analysis: {stability: false}` to the base for the fastest atlas.
base:
  model: {preset: ostrich}
  gait:
    speed: 4.0
    duty_factor: {target: 0.5}
  vp: {radius: 0.0, frame: body, mode: exact}
  free:
    damping: {min: 0, max: 20000}
    touchdown_angle_deg: {min: 20, max: 85}
  objective:
    - {name: positive_hip_work, weight: 1}
grid:
  product:
    gait.speed: [
      3, 3.2308, 3.4615, 3.6923, 3.9231, 4.1538, 4.3846, 4.6154, 4.8462, 5.0769,
      5.3077, 5.5385, 5.7692, 6, 6.2308, 6.4615, 6.6923, 6.9231, 7.1538, 7.3846,
      7.6154, 7.8462, 8.0769, 8.3077, 8.5385, 8.7692, 9, 9.2308, 9.4615, 9.6923,
      9.9231, 10.1538, 10.3846, 10.6154, 10.8462, 11.0769, 11.3077, 11.5385, 11.7692, 12]
    vp.radius: [
      -0.6, -0.5755, -0.551, -0.5265, -0.502, -0.4776, -0.4531, -0.4286, -0.4041, -0.3796,
      -0.3551, -0.3306, -0.3061, -0.2816, -0.2571, -0.2327, -0.2082, -0.1837, -0.1592, -0.1347,
      -0.1102, -0.0857, -0.0612, -0.0367, -0.0122, 0.0122, 0.0367, 0.0612, 0.0857, 0.1102,
      0.1347, 0.1592, 0.1837, 0.2082, 0.2327, 0.2571, 0.2816, 0.3061, 0.3306, 0.3551,
      0.3796, 0.4041, 0.4286, 0.4531, 0.4776, 0.502, 0.5265, 0.551, 0.5755, 0.6]
overrides:
  - when: {vp.radius: {max: 0.0}}
    set: {vp.frame: world}
output:
  directory: results/atlas
  table: npz
  case_files: certified
