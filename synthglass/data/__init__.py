"""Torch datasets over native runs and GS3D roots: one sample schema, whole-sample transforms
and weighted mixtures of sources (see `schema` for the keys); which frames they hold is
`formats.splits`."""
