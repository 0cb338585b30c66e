# A curtain wall of facets with small angular differences (multi-angle glass).
# Lists only what differs from the defaults (default.yaml lists every field with its
# docstring); [lo, hi] is drawn uniformly per scene, {option: weight} is a weighted choice.

family: curtain_wall
builder: curtain_wall
description: >-
  A room behind a faceted curtain wall (arc or zigzag, 2 to 15 degrees between neighbouring
  facets, often coated or tinted glass), seen from inside or from the street in front of it.
curtain_wall:
  facets: [4, 12]
  facet_width_m: [0.9, 2.2]
panes:
  tint_strength: [0.0, 0.25]
  tint_color: {float_glass: 0.5, grey: 0.3, bronze: 0.2}
  coated_probability: 0.4
  mullion_width_m: [0.05, 0.12]
  frame_depth_m: [0.08, 0.2]
  frame_profile: {box: 0.7, beaded: 0.3}
  dirt_probability: 0.05
exterior:
  ground_below_floor_m: [0.05, 0.6]
  buildings: [3, 10]
  trees: [0, 6]
camera:
  multi_plane_probability: 0.8
  multi_plane_min: [3, 8]
  distance_to_glass_m: [0.5, 12.0]
  oblique_angle_deg: [-65.0, 65.0]
lighting:
  mode: {day: 0.45, overcast: 0.15, night: 0.4}
