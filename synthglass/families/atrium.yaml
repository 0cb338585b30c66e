# A library or atrium: glass balustrades on several levels.
# Lists only what differs from the defaults (default.yaml lists every field with its
# docstring); [lo, hi] is drawn uniformly per scene, {option: weight} is a weighted choice.

family: atrium
builder: atrium
description: >-
  A hall of two to four storeys with walkways around a central void, frameless glass balustrades
  (closed slabs) along its edges, coplanar across storeys, bookshelves, and sometimes a glass roof.
panes:
  frosted_band_probability: 0.0
  dirt_probability: 0.1
  sticker_probability: 0.05
  frame_profile: {box: 0.4, patch: 0.6}
camera:
  multi_plane_probability: 0.8
  multi_plane_min: [2, 5]
  distance_to_glass_m: [0.3, 12.0]
  oblique_angle_deg: [-60.0, 60.0]
  pitch_handheld_deg: [-25.0, 35.0]
  pitch_robot_deg: [-5.0, 40.0]
furniture:
  count: [6, 20]
  kinds: {table: 0.25, chair: 0.2, shelf: 0.3, cabinet: 0.05, person: 0.1, plant: 0.1}
lighting:
  mode: {day: 0.45, overcast: 0.15, night: 0.4}
  lights_on_by_day_probability: 0.7
  ceiling_light_spacing_m: [3.0, 5.0]
