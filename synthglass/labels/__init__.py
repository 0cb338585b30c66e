"""Exact labels from geometry, no renderer: one ray through each pixel centre, cast with
`synthglass.scene.raycast` (the one ray-rect rule, which the scene builders' lines of sight use too).

- `compute`: a Scene's instances, plane ids, glass and scene depth, centerness and planes;
- `centerness`: the paper's centerness of one instance, exact;
- `agreement`: the labels against Mitsuba's own first hits (the measured edge band).
"""
