# Meeting-room glass boxes in an open-plan office (perpendicular panes).
# Lists only what differs from the defaults (default.yaml lists every field with its
# docstring); [lo, hi] is drawn uniformly per scene, {option: weight} is a weighted choice.

family: meeting_room
builder: meeting_room
description: >-
  One or two glass boxes standing in an open office: glazed walls meeting at right angles (posts or
  butt joints), doors, frosted bands, sometimes their own ceiling; windows in the outer walls.
room:
  width_m: [9.0, 18.0]
  depth_m: [8.0, 16.0]
  height_m: [2.7, 3.6]
panes:
  count: [1, 6]
  partition_frameless_probability: 0.5
  partition_base_probability: 0.1
  partition_door_probability: 1.0
  door_leaves: [1, 2]
  frosted_band_probability: 0.5
  sticker_probability: 0.15
  dirt_probability: 0.1
  frame_profile: {box: 0.5, beaded: 0.3, patch: 0.2}
furniture:
  count: [6, 16]
  kinds: {table: 0.35, chair: 0.3, cabinet: 0.1, shelf: 0.05, person: 0.1, plant: 0.1}
lighting:
  mode: {day: 0.45, overcast: 0.15, night: 0.4}
camera:
  multi_plane_probability: 0.8
  multi_plane_min: [2, 4]
