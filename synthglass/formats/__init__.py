"""Dataset files (no torch): `native` (synthglass/1 sample folders), `gs3d` (the real dataset's
layout), `export_gs3d` (native run -> GS3D), and their building blocks `exr`, `png`, `jsonio`
(deterministic bytes, errors that name the file), and `splits` (which frames are train,
validation and test: the one split rule)."""
