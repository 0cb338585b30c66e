"""MonoGlass3D network: shapes, gradients, variants, parameter counts, backbone weight loading."""

from __future__ import annotations

import argparse
import json

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("timm")

from synthglass.commands import model_summary  # noqa: E402
from synthglass.errors import UserError  # noqa: E402
from synthglass.model import (  # noqa: E402
    BackboneWeightsError,
    DinoV2Backbone,
    MonoGlass3D,
    full_config,
    init_backbone_weights,
    seg_only_config,
    build,
    small_cnn_config,
    small_config,
    tiny,
    tiny_config,
)

TINY_BACKBONE = dict(embed_dim=48, depth=3, num_heads=2)


@pytest.fixture(autouse=True)
def _seed():
    torch.manual_seed(0)


def test_output_shapes_at_training_size():
    model = MonoGlass3D(tiny_config()).eval()
    with torch.no_grad():
        output = model(torch.rand(1, 3, 504, 630))
    assert output["seg_logits"].shape == (1, 1, 504, 630)
    assert output["plane"].shape == (1, 3, 504, 630)
    for key, channels in (("stage_centerness_logits", 1), ("stage_seg_logits", 1), ("stage_plane", 3)):
        assert [tuple(x.shape) for x in output[key]] == [(1, channels, 36, 45)] * 3
    angles = torch.cat([output["plane"][:, :2].flatten(), output["stage_plane"][0][:, :2].flatten()])
    assert angles.abs().max() < torch.pi / 2


def test_every_trainable_parameter_gets_a_gradient():
    model = MonoGlass3D(tiny_config(dropout=0.0))
    output = model(torch.rand(2, 3, 42, 56))
    tensors = [output["seg_logits"], output["plane"], *output["stage_centerness_logits"],
               *output["stage_seg_logits"], *output["stage_plane"]]
    sum(x.square().mean() for x in tensors).backward()
    without = [name for name, p in model.named_parameters()
               if p.requires_grad and (p.grad is None or not torch.any(p.grad != 0))]
    assert without == []
    assert all(torch.isfinite(p.grad).all() for p in model.parameters())


@pytest.mark.parametrize(
    "changes, stages, centerness",
    [
        (dict(adaptive_fusion=False), 3, 0),
        (dict(self_attention=False), 3, 3),
        (dict(cross_attention=False), 3, 3),
        (dict(adaptive_fusion=False, self_attention=False, cross_attention=False), 3, 0),
        (dict(cascades=False), 1, 1),
    ],
)
def test_ablation_flags_keep_the_output_contract(changes, stages, centerness):
    model = MonoGlass3D(tiny_config(**changes)).eval()
    with torch.no_grad():
        output = model(torch.rand(1, 3, 28, 42))
    assert output["seg_logits"].shape == (1, 1, 28, 42)
    assert output["plane"].shape == (1, 3, 28, 42)
    assert len(output["stage_seg_logits"]) == len(output["stage_plane"]) == stages
    assert len(output["stage_centerness_logits"]) == centerness


def test_segmentation_only_model_has_no_plane_outputs():
    model = MonoGlass3D(tiny_config(predict_plane=False)).eval()
    with torch.no_grad():
        output = model(torch.rand(1, 3, 28, 42))
    assert "plane" not in output and "stage_plane" not in output
    assert output["seg_logits"].shape == (1, 1, 28, 42)
    assert not any("plane" in name for name, _ in model.named_parameters())


def test_input_size_must_be_a_multiple_of_the_patch():
    with pytest.raises(ValueError, match="multiples of 14"):
        MonoGlass3D(tiny_config())(torch.rand(1, 3, 30, 42))


def test_parameter_counts_match_the_paper():
    full_counts = MonoGlass3D(full_config()).parameter_counts()
    assert abs(full_counts["total"] - 52.43e6) < 0.01 * 52.43e6
    assert abs(full_counts["backbone"] - 22.06e6) < 0.001 * 22.06e6
    assert sum(v for k, v in full_counts.items() if k != "total") == full_counts["total"]
    seg_total = MonoGlass3D(seg_only_config()).parameter_counts()["total"]
    assert abs(seg_total - 34.0e6) < 0.01 * 34.0e6


def test_small_variant_is_the_full_code_path_at_cpu_size():
    """The CPU study's model: 3-8M parameters (docs/study/cpu), every output of the full model."""
    model = MonoGlass3D(small_config()).eval()
    assert 3e6 <= model.parameter_counts()["total"] <= 8e6
    with torch.no_grad():
        out = model(torch.rand(1, 3, 182, 224))
    assert out["seg_logits"].shape == (1, 1, 182, 224) and out["plane"].shape == (1, 3, 182, 224)
    assert len(out["stage_seg_logits"]) == 3


def test_small_cnn_variant_feeds_the_same_fusion_from_a_resnet():
    """The CPU study's departure: a timm ResNet encoder, its levels resampled to the H/14 grid."""
    model = MonoGlass3D(small_cnn_config()).eval()
    assert 3e6 <= model.parameter_counts()["total"] <= 8e6
    with torch.no_grad():
        out = model(torch.rand(1, 3, 182, 224))
    assert out["seg_logits"].shape == (1, 1, 182, 224) and out["plane"].shape == (1, 3, 182, 224)
    assert [tuple(x.shape) for x in out["stage_plane"]] == [(1, 3, 13, 16)] * 3
    assert model.backbone.level_dims == (64, 128, 256)
    with pytest.raises(UserError, match="from scratch"):
        build("small-cnn", "weights/depth_anything_v2_vits.pth")
    with pytest.raises(ValueError, match="encoder"):
        small_config(encoder="resnet")


def test_small_cnn_fusion_grid_is_a_setting():
    """cnn_grid 7 doubles the fusion grid both ways; the parameters and the outputs' size stay."""
    coarse, fine = MonoGlass3D(small_cnn_config()), MonoGlass3D(small_cnn_config(cnn_grid=7)).eval()
    assert fine.parameter_counts() == coarse.parameter_counts()
    with torch.no_grad():
        out = fine(torch.rand(1, 3, 84, 112))
    assert out["seg_logits"].shape == (1, 1, 84, 112) and out["plane"].shape == (1, 3, 84, 112)
    assert [tuple(x.shape) for x in out["stage_seg_logits"]] == [(1, 1, 12, 16)] * 3
    with pytest.raises(ValueError, match="multiples of 7"):
        fine(torch.rand(1, 3, 80, 112))
    with pytest.raises(ValueError, match="cnn_grid"):
        small_cnn_config(cnn_grid=0)


def test_model_summary_command_prints_json(capsys):
    assert model_summary.run(argparse.Namespace(variant="tiny", json=True)) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["total_params"] == sum(p.numel() for p in MonoGlass3D(tiny_config()).parameters())
    assert 0 < result["backbone_params"] < result["total_params"]
    with pytest.raises(UserError, match="unknown --variant"):
        model_summary.run(argparse.Namespace(variant="huge", json=False))


# ----------------------------------------------------------------------------- backbone weights


def _reference_weights():
    """A backbone state dict with values unlike a fresh model's (another seed)."""
    torch.manual_seed(123)
    source = DinoV2Backbone(**TINY_BACKBONE)
    return {key: value + torch.randn_like(value) for key, value in source.vit.state_dict().items()}


def _assert_filled_with(backbone, weights):
    loaded = backbone.vit.state_dict()
    assert loaded.keys() == weights.keys()
    for key, value in weights.items():
        assert torch.equal(loaded[key], value), key


def test_depth_anything_checkpoint_fills_every_backbone_tensor(tmp_path):
    weights = _reference_weights()
    checkpoint = {f"pretrained.{key}": value for key, value in weights.items()}
    checkpoint["pretrained.mask_token"] = torch.zeros(1, TINY_BACKBONE["embed_dim"])
    checkpoint["depth_head.projects.0.weight"] = torch.ones(4, 48, 1, 1)
    checkpoint["depth_head.scratch.output_conv2.2.bias"] = torch.ones(1)
    path = tmp_path / "depth_anything_v2_vits.pth"
    torch.save(checkpoint, path)
    backbone = DinoV2Backbone(**TINY_BACKBONE)
    assert backbone.load_weights(path) == "depth_anything_v2"
    _assert_filled_with(backbone, weights)


def test_dinov2_checkpoint_with_mask_token_and_chunked_blocks_loads(tmp_path):
    weights = _reference_weights()
    checkpoint = {key.replace("blocks.", "blocks.0.", 1) if key.startswith("blocks.") else key: value
                  for key, value in weights.items()}
    checkpoint["mask_token"] = torch.zeros(1, TINY_BACKBONE["embed_dim"])
    torch.save({"model": checkpoint}, tmp_path / "dinov2.pth")
    backbone = DinoV2Backbone(**TINY_BACKBONE)
    assert backbone.load_weights(tmp_path / "dinov2.pth") == "dinov2/timm"
    _assert_filled_with(backbone, weights)


def test_position_embedding_of_another_grid_is_resampled(tmp_path):
    weights = _reference_weights()
    weights["pos_embed"] = torch.randn(1, 1 + 16 * 16, TINY_BACKBONE["embed_dim"])  # 224 x 224
    torch.save(weights, tmp_path / "vit224.pth")
    backbone = DinoV2Backbone(**TINY_BACKBONE)
    backbone.load_weights(tmp_path / "vit224.pth")
    assert backbone.vit.pos_embed.shape == (1, 1 + 37 * 37, TINY_BACKBONE["embed_dim"])
    assert torch.equal(backbone.vit.pos_embed[0, 0], weights["pos_embed"][0, 0])  # class token kept


def test_wrong_prefix_fails_and_lists_the_keys(tmp_path):
    weights = _reference_weights()
    torch.save({f"encoder.{key}": value for key, value in weights.items()}, tmp_path / "wrong.pth")
    backbone = DinoV2Backbone(**TINY_BACKBONE)
    before = {key: value.clone() for key, value in backbone.vit.state_dict().items()}
    with pytest.raises(BackboneWeightsError) as caught:
        backbone.load_weights(tmp_path / "wrong.pth")
    error = caught.value
    assert sorted(error.missing) == sorted(weights)
    assert sorted(error.unexpected) == sorted(f"encoder.{key}" for key in weights)
    message = str(error)
    assert f"{len(weights)} missing (cls_token, pos_embed" in message
    assert "unexpected (encoder.cls_token" in message
    assert all(torch.equal(value, before[key]) for key, value in backbone.vit.state_dict().items())


def test_extra_or_misshapen_encoder_keys_fail(tmp_path):
    weights = _reference_weights()
    extra = {f"pretrained.{key}": value for key, value in weights.items()}
    extra["pretrained.register_tokens"] = torch.zeros(1, 4, 48)
    torch.save(extra, tmp_path / "registers.pth")
    with pytest.raises(BackboneWeightsError, match="1 unexpected \\(register_tokens\\)"):
        DinoV2Backbone(**TINY_BACKBONE).load_weights(tmp_path / "registers.pth")
    misshapen = dict(weights, **{"blocks.0.mlp.fc1.weight": torch.zeros(10, 48)})
    torch.save(misshapen, tmp_path / "misshapen.pth")
    with pytest.raises(BackboneWeightsError, match="blocks.0.mlp.fc1.weight"):
        DinoV2Backbone(**TINY_BACKBONE).load_weights(tmp_path / "misshapen.pth")


def test_missing_or_unreadable_file_is_a_user_error(tmp_path):
    backbone = DinoV2Backbone(**TINY_BACKBONE)
    with pytest.raises(UserError, match="not found"):
        backbone.load_weights(tmp_path / "absent.pth")
    (tmp_path / "junk.pth").write_text("not a checkpoint")
    with pytest.raises(UserError, match="not a readable torch checkpoint"):
        backbone.load_weights(tmp_path / "junk.pth")


def test_no_weights_warns_and_keeps_random_init():
    with pytest.warns(UserWarning, match="random initialisation"):
        model = tiny()
    with pytest.warns(UserWarning, match="random initialisation"):
        assert init_backbone_weights(model.backbone, None) is None
