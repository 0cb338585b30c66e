"""Labels equal what the renderer shows, on every scene family (CONVENTIONS: Instances and masks).

For 5 seeds of each family, `instances.png`'s pane ids are compared with Mitsuba's own first hit
at every pixel centre (`pixel_hits`, shape `pane_<k>` = pane k, anything else 0), and glass depth
with the rule (a slab's plane is its camera-facing face's; depth 0 where that plane lies farther
along the ray from the hit than the slab's thickness). They must agree everywhere outside the
tolerance band of `synthglass.labels.agreement`: pixel centres whose first hit changes within
BAND_RADIUS_PX (1e-3 px) of them, i.e. centres at an edge between two surfaces, where float32
triangles and float64 rectangles may part. The band's pixel count is printed and bounded.

Only scenes are built and rays cast (no RGB), with Mitsuba's scalar variant: its first hits are
those of the LLVM variant (both intersect through Embree), and it compiles no kernel per scene.
"""

from __future__ import annotations

import numpy as np
import pytest

from synthglass import resources
from synthglass.family_config import load_family
from synthglass.labels import agreement as label_agreement
from synthglass.labels.compute import compute_labels
from synthglass.scene import build_scene, scene_rng

FAMILIES = [name for name in resources.names(resources.FAMILIES) if name != "mix"]
SEEDS = range(5)
WIDTH, HEIGHT = 40, 32
# At most this many band pixels per family over its 5 images (0.5 % of 6400 pixels).
BAND_PIXELS_MAX = 32


@pytest.fixture(scope="module")
def hits(mitsuba_variant):
    """pixel_hits with the scalar variant, which is switched back to the session's afterwards."""
    import mitsuba as mi

    from synthglass.render.mitsuba import pixel_hits

    mi.set_variant("scalar_rgb")
    yield pixel_hits
    mi.set_variant(mitsuba_variant)


def disagreement_report(scene, labels, found: dict, agreement) -> str:
    """The first few pixels outside the bands where labels and the rule part, for the message."""
    wrong = (agreement.disagree | agreement.depth_wrong) & ~agreement.band & ~agreement.depth_band
    lines = []
    for v, u in list(zip(*np.nonzero(wrong)))[:5]:
        lines.append(f"  pixel ({u}, {v}): label pane {labels.instances[v, u]} depth "
                     f"{labels.glass_depth[v, u]:.6g}, Mitsuba hits {found['shape_id'][v, u] or 'nothing'}")
    return f"{scene.family}: {int(wrong.sum())} pixels\n" + "\n".join(lines)


@pytest.mark.parametrize("family", FAMILIES)
def test_labels_follow_mitsubas_first_hits(family, hits):
    config = load_family(resources.scene_file(family))
    band_pixels = glass_pixels = 0
    for seed in SEEDS:
        scene = build_scene(config, scene_rng(seed, 0))
        labels = compute_labels(scene, WIDTH, HEIGHT)
        found = hits(scene, WIDTH, HEIGHT)
        agreement = label_agreement.compare(scene, labels.instances, labels.glass_depth, found)
        counts = agreement.counts()
        assert counts["disagree_outside_band"] == 0, disagreement_report(scene, labels, found, agreement)
        assert counts["depth_wrong_outside_band"] == 0, disagreement_report(scene, labels, found, agreement)
        band_pixels += counts["band"]
        glass_pixels += int((labels.instances > 0).sum())
    print(f"{family}: band {band_pixels} of {len(SEEDS) * WIDTH * HEIGHT} pixels, {glass_pixels} glass")
    assert glass_pixels > 0
    assert band_pixels <= BAND_PIXELS_MAX


def test_display_case_top_slab_is_glass_where_mitsuba_sees_it(hits):
    """Issue 13's case: run seed 11, sample 2 (layered, a display case) at 160x128, where the
    case's 12 mm top slab, seen from about its own height, showed as background."""
    scene = build_scene(load_family(resources.scene_file("mix")), scene_rng(11, 2))
    assert scene.info["builder"] == "layered"
    labels = compute_labels(scene, 160, 128)
    found = hits(scene, 160, 128)
    agreement = label_agreement.compare(scene, labels.instances, labels.glass_depth, found)
    counts = agreement.counts()
    assert counts["disagree_outside_band"] == 0, disagreement_report(scene, labels, found, agreement)
    assert counts["depth_wrong_outside_band"] == 0, disagreement_report(scene, labels, found, agreement)
    slabs = {pane.id for pane in scene.panes if pane.thickness > 0}
    assert np.isin(labels.instances, list(slabs)).sum() > 500
