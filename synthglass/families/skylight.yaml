# Skylights and glass ceilings: horizontal glass above the camera.
# Lists only what differs from the defaults (default.yaml lists every field with its
# docstring); [lo, hi] is drawn uniformly per scene, {option: weight} is a weighted choice.

family: skylight
builder: skylight
description: >-
  A room whose ceiling has skylight openings, a glass ceiling or a pitched lantern, looked up at
  (theta1 near +-pi/2 for a level camera: the pole case), sometimes with windows too.
room:
  width_m: [5.0, 14.0]
  depth_m: [5.0, 14.0]
  height_m: [2.7, 4.5]
panes:
  count: [1, 4]
camera:
  multi_plane_probability: 0.7
  pitch_handheld_deg: [0.0, 70.0]
  pitch_robot_deg: [5.0, 75.0]
  oblique_angle_deg: [-60.0, 60.0]
  distance_to_glass_m: [0.5, 6.0]
lighting:
  mode: {day: 0.45, overcast: 0.2, night: 0.35}
