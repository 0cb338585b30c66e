# An office with windows.
# Lists only what differs from the defaults (default.yaml lists every field with its
# docstring); [lo, hi] is drawn uniformly per scene, {option: weight} is a weighted choice.

family: office
builder: room
description: >-
  An open-plan office: long window bands (often floor to ceiling, with transoms) in its outer walls,
  sometimes a glass partition or door; desks, chairs, cabinets and people.
room:
  width_m: [6.0, 16.0]
  depth_m: [6.0, 14.0]
  height_m: [2.6, 3.4]
panes:
  count: [4, 24]
  elements: {window_band: 0.75, door: 0.05, partition: 0.2}
  window_panes: [2, 6]
  window_full_height_probability: 0.45
  window_transom_probability: 0.35
  tint_strength: [0.0, 0.15]
  tint_color: {float_glass: 0.7, grey: 0.2, bronze: 0.1}
  coated_probability: 0.2
  frame_profile: {box: 0.6, beaded: 0.4}
  frosted_band_probability: 0.15
  sticker_probability: 0.05
  dirt_probability: 0.05
furniture:
  count: [6, 16]
  kinds: {table: 0.3, chair: 0.25, shelf: 0.1, cabinet: 0.15, person: 0.1, plant: 0.1}
lighting:
  mode: {day: 0.45, overcast: 0.15, night: 0.4}
  lights_on_by_day_probability: 0.8
exterior:
  trees: [0, 8]
camera:
  multi_plane_probability: 0.7
