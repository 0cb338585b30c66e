# Escalators and staircases with tilted glass balustrades.
# Lists only what differs from the defaults (default.yaml lists every field with its
# docstring); [lo, hi] is drawn uniformly per scene, {option: weight} is a weighted choice.

family: stair
builder: stair
description: >-
  One or two escalators or flights of stairs up to a mezzanine; their glass balustrades run along
  the incline and lean outwards (tilted planes); the mezzanine edge has a glass balustrade too.
stair:
  tilt_deg: [3.0, 12.0]
panes:
  frame_profile: {box: 0.3, patch: 0.7}
  frosted_band_probability: 0.0
  dirt_probability: 0.1
camera:
  multi_plane_probability: 0.8
  multi_plane_min: [2, 5]
  distance_to_glass_m: [0.3, 8.0]
  oblique_angle_deg: [-75.0, 75.0]
  pitch_handheld_deg: [-25.0, 30.0]
  pitch_robot_deg: [-5.0, 35.0]
furniture:
  count: [2, 10]
lighting:
  mode: {day: 0.45, overcast: 0.15, night: 0.4}
  ceiling_light_spacing_m: [2.5, 4.5]
  lights_on_by_day_probability: 0.7
