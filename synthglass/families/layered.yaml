# Glass behind glass: layered partitions, double doors and display cases.
# Lists only what differs from the defaults (default.yaml lists every field with its
# docstring); [lo, hi] is drawn uniformly per scene, {option: weight} is a weighted choice.

family: layered
builder: layered
description: >-
  A room crossed by two or three parallel glazed partitions (doors and double doors) and glass display
  cases on plinths; the camera looks through two panes in part of every image.
room:
  width_m: [5.0, 10.0]
  depth_m: [7.0, 14.0]
  height_m: [2.6, 3.6]
panes:
  count: [1, 3]
  partition_frameless_probability: 0.5
  partition_door_probability: 0.6
  door_leaves: [1, 2]
  thickness_m: [0.008, 0.012]
  slab_probability: 0.3
  frosted_band_probability: 0.25
  sticker_probability: 0.2
  dirt_probability: 0.15
  frame_profile: {box: 0.5, beaded: 0.3, patch: 0.2}
lighting:
  mode: {day: 0.4, overcast: 0.15, night: 0.45}
camera:
  multi_plane_probability: 0.7
  multi_plane_min: [2, 4]
  distance_to_glass_m: [0.07, 4.0]
  oblique_angle_deg: [-40.0, 40.0]
