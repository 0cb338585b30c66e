"""Exact labels from geometry, no renderer: one ray through each pixel centre.

- `raycast`: rectangles as arrays and the one ray-rect intersection rule (also the scene
  builders' lines of sight);
- `compute`: a Scene's instances, plane ids, glass and scene depth, centerness and planes;
- `centerness`: the paper's centerness of one instance, exact;
- `agreement`: the labels against Mitsuba's own first hits (the measured edge band).
"""
