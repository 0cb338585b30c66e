"""MonoGlass3D network: DINOv2 backbone, adaptive fusion stages, attention, upsampling heads."""

from synthglass.model.backbone import (
    BackboneWeightsError,
    DinoV2Backbone,
    init_backbone_weights,
    read_encoder_state_dict,
)
from synthglass.model.network import (
    VARIANTS,
    MonoGlass3D,
    MonoGlass3DConfig,
    build,
    full,
    full_config,
    seg_only,
    seg_only_config,
    tiny,
    small_cnn_config,
    small_config,
    tiny_config,
)

__all__ = [
    "VARIANTS",
    "BackboneWeightsError",
    "DinoV2Backbone",
    "MonoGlass3D",
    "MonoGlass3DConfig",
    "build",
    "full",
    "full_config",
    "init_backbone_weights",
    "read_encoder_state_dict",
    "seg_only",
    "seg_only_config",
    "tiny",
    "small_cnn_config",
    "small_config",
    "tiny_config",
]
