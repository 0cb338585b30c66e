# A shop or cafe front in a street, seen from outside and inside.
# Lists only what differs from the defaults (default.yaml lists every field with its
# docstring); [lo, hi] is drawn uniformly per scene, {option: weight} is a weighted choice.

family: shopfront
builder: shopfront
description: >-
  A street with a shop front (windows, transoms, a glass door, sometimes a recessed entrance with
  side lights), upper storeys with windows, sidewalk, road, parked cars, lamp posts, trees and the
  buildings opposite; the camera stands in the street (outdoor) or in the shop looking out.
panes:
  door_leaves: [1, 2]
  frame_width_m: [0.04, 0.12]
  frame_profile: {box: 0.6, beaded: 0.4}
  sticker_probability: 0.35
  sticker_count: [1, 5]
  frosted_band_probability: 0.1
  dirt_probability: 0.05
  tint_strength: [0.0, 0.1]
camera:
  multi_plane_probability: 0.3
  min_glass_fraction: 0.08
  height_mode: {handheld: 0.7, robot: 0.3}
  distance_to_glass_m: [0.3, 14.0]
  oblique_angle_deg: [-60.0, 60.0]
  pitch_handheld_deg: [-15.0, 20.0]
furniture:
  count: [4, 14]
  kinds: {table: 0.2, chair: 0.2, shelf: 0.1, cabinet: 0.05, person: 0.15, plant: 0.05, bench: 0.05, bin: 0.05, car: 0.1, crate: 0.05}
exterior:
  buildings: [2, 8]
  trees: [0, 4]
lighting:
  mode: {day: 0.45, overcast: 0.15, night: 0.4}
shopfront:
  storeys_above: [0, 3]
