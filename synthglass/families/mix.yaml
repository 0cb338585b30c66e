# The default scene mix: every family, drawn per sample with probability weight / sum of weights.
# `synthglass render` uses this family when no --scene is given. Together the members cover 1 to
# 10+ glass planes per image, glass depths from a few centimetres (close-up cameras from 0.07 m) to
# about 20 m (corridors, atria, streets), indoor and outdoor views, and about 40% night scenes; the
# families whose views show several planes (curtain walls, meeting rooms) weigh a little more.
# `benchmarks/scene_coverage.py` measures what a run of the mix covers, without rendering.
family: mix
builder: mix
description: >-
  All scene families: rooms, offices, corridors, shop fronts, atria, stairs and escalators, curtain
  walls, meeting-room glass boxes, glass behind glass, skylights.
mix:
  - {file: default.yaml, weight: 0.7}
  - {file: office.yaml, weight: 1.0}
  - {file: corridor.yaml, weight: 1.0}
  - {file: shopfront.yaml, weight: 1.0}
  - {file: atrium.yaml, weight: 1.0}
  - {file: stair.yaml, weight: 1.0}
  - {file: curtain_wall.yaml, weight: 1.4}
  - {file: meeting_room.yaml, weight: 1.2}
  - {file: layered.yaml, weight: 1.0}
  - {file: skylight.yaml, weight: 0.7}
