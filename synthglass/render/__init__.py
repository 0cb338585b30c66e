"""The only package that imports Mitsuba: variant selection, Scene -> Mitsuba, render, export.

- `variant.select_variant`: pick and set the Mitsuba variant (and a working libLLVM) once per process.
- `scene_spec.scene_spec`: a Scene as meshes, BSDFs and emitters (no mitsuba import).
- `mitsuba.render_scene`, `mitsuba.pixel_hits`: path-traced images and Mitsuba's first hits.
- `scene_xml.write_scene_xml`: the same scene as scene.xml + PLY meshes + EXR images.
- `tonemap`: exposure and the sRGB curve (numpy only).

Importing this package imports nothing from Mitsuba or Dr.Jit.
"""

MIN_MAX_DEPTH = 2
"""The shortest light path (`max_depth`) any render is made with: light must pass glass (a path
of one segment ends at the first surface it meets). Render settings declare it as their bound
(job/worker.RenderSettings) and `scene_spec` refuses less."""
ROULETTE_DEPTH = 3
"""The render setting `rr_depth`'s default: the path depth from which Russian roulette may end
paths. Earlier than volpath's own (VOLPATH_RR_DEPTH): most paths of the families' scenes end at
depths 5-8 and a packet of the kernel runs to its longest path, so this traces about a fifth
cheaper for at most 0.3 dB on every family (BENCHMARKS.md, "The quality table with an earlier
roulette"; image method 4)."""
VOLPATH_RR_DEPTH = 5
"""The depth at which `volpath` starts Russian roulette unless told otherwise (Mitsuba's default
`rr_depth`): left out of the integrator, run records and meta.json where a render uses it, so
renders made at it before the setting existed keep their specs and records."""
