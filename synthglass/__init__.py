"""synthglass: synthetic glass scenes, exact 3D glass labels and sim-to-real pretraining."""

__version__ = "0.1.0"
