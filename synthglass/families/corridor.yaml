# A corridor with glass partitions and doors.
# Lists only what differs from the defaults (default.yaml lists every field with its
# docstring); [lo, hi] is drawn uniformly per scene, {option: weight} is a weighted choice.

family: corridor
builder: corridor
description: >-
  A long corridor with rooms behind glazed walls (partitions with doors, frosted bands, stickers; often
  set back in niches, parallel planes) on one or both sides, glass doors at its far end; cameras often
  look along it (glass nearly parallel to the optical axis, depths to 20+ m).
panes:
  count: [4, 28]
  partition_panes: [1, 4]
  partition_frameless_probability: 0.35
  partition_base_probability: 0.2
  partition_door_probability: 0.5
  frosted_band_probability: 0.3
  sticker_probability: 0.15
  dirt_probability: 0.1
  frame_profile: {box: 0.6, beaded: 0.3, patch: 0.1}
camera:
  multi_plane_probability: 0.85
  multi_plane_min: [2, 4]
  distance_to_glass_m: [0.2, 3.0]
  oblique_angle_deg: [-80.0, 80.0]
  yaw_jitter_deg: [-25.0, 25.0]
  along_glass_probability: 0.6
furniture:
  count: [3, 12]
lighting:
  mode: {day: 0.45, overcast: 0.1, night: 0.45}
corridor:
  setback_probability: 0.75
