"""The render template (render/template.py): samples keep their bytes whatever was rendered before
or however large the template is, scenes that fit compile nothing new, and bigger scenes grow it.

Each test builds its own SceneTemplate, renders with real Mitsuba
and compares with the plain one-off load of the same SceneSpec (render/mitsuba.py's load_spec,
which is also what scene.xml describes).
"""

from __future__ import annotations

import numpy as np
import pytest

from synthglass.scene.types import AreaLight, GlassMaterial, Material, Pane, Rect, SkyLight, SunLight, Surface
from tests.conftest import TINY_HEIGHT, TINY_MAX_DEPTH, TINY_SPP, TINY_WIDTH, make_room_scene, pane_rect

SEED = 7


def varied_scene(panes: int = 1, sun: bool = False, lights: int = 1, shade: float = 0.6):
    """The test room with `panes` panes of distinct tints, extra ceiling lights, a sun, a shade."""
    scene = make_room_scene(wall_color=(shade, 0.5, 0.4), sky=SkyLight(image=np.full((8, 16, 3), 0.3, np.float32)))
    scene.panes = [Pane(k + 1, "window", pane_rect(z=2.0 + 0.4 * k, x=0.6 * k - 0.3),
                        GlassMaterial(tint=(1.0, 1.0 - 0.05 * k, 0.95))) for k in range(panes)]
    for k in range(1, lights):
        rect = Rect((-1.5 + 0.5 * k, 3.0, 3.5), (1.0, 0.0, 0.0), (0.0, 0.0, 1.0), 0.2, 0.2)
        scene.lights.append(AreaLight(rect, (2.0 + k, 2.0, 2.0)))
    if sun:
        scene.lights.append(SunLight(direction=(0.3, -1.0, 0.6), irradiance=(3.0, 2.8, 2.5)))
    scene.surfaces.append(Surface("metal box", scene.surfaces[2].shape, Material(kind="metal", roughness=0.2)))
    return scene


@pytest.fixture(autouse=True)
def alone(mitsuba_variant):
    """Nothing else of Mitsuba's alive: Dr.Jit compiles every live BSDF, shape and emitter of
    the process into a scene's calls, so other tests' objects, collected at some random moment,
    would change the kernels under test (a render job has one template per process)."""
    import gc

    gc.collect()
    yield
    gc.collect()


@pytest.fixture(scope="module")
def tools(mitsuba_variant):
    import drjit as dr
    import mitsuba as mi

    from synthglass.render.mitsuba import load_spec
    from synthglass.render.scene_spec import scene_spec
    from synthglass.render.template import SceneTemplate

    def spec(scene):
        return scene_spec(scene, TINY_WIDTH, TINY_HEIGHT, TINY_SPP, TINY_MAX_DEPTH, SEED)

    def render(template, scene):
        return np.array(mi.render(template.load(spec(scene)), spp=TINY_SPP, seed=SEED))

    def one_off(scene):
        loaded = load_spec(spec(scene))
        image = np.array(mi.render(loaded, spp=TINY_SPP, seed=0))
        del loaded
        return image

    def compiled(action):
        """Kernels that `action()` compiled (not found in Dr.Jit's memory cache)."""
        dr.set_flag(dr.JitFlag.KernelHistory, True)
        try:
            dr.kernel_history()
            action()
            return [k for k in dr.kernel_history() if k["type"] == dr.KernelType.JIT and not k["cache_hit"]]
        finally:
            dr.set_flag(dr.JitFlag.KernelHistory, False)

    return {"spec": spec, "render": render, "one_off": one_off, "compiled": compiled, "Template": SceneTemplate}


def test_sample_bytes_do_not_depend_on_history_or_template_size(tools):
    scene = varied_scene(panes=2, sun=True, lights=2)
    reference = tools["one_off"](scene)
    fresh = tools["Template"]()
    np.testing.assert_array_equal(tools["render"](fresh, scene), reference)
    # A template sized for bigger scenes, after rendering others (different lights, no sun).
    big = tools["Template"]()
    big.reserve([tools["spec"](varied_scene(panes=5, sun=True, lights=6))])
    tools["render"](big, varied_scene(panes=3, lights=4, shade=0.2))
    tools["render"](big, varied_scene(panes=1))
    assert sum(big.layout.meshes.values()) > sum(fresh.layout.meshes.values())
    np.testing.assert_array_equal(tools["render"](big, scene), reference)


def test_scenes_that_fit_compile_no_new_kernels(tools):
    template = tools["Template"]()
    template.reserve([tools["spec"](varied_scene(panes=4, sun=True, lights=4))])
    tools["render"](template, varied_scene(panes=4, sun=True, lights=4))  # compiles the template's kernels
    rebuilds = template.rebuilds
    for scene in (varied_scene(panes=2, lights=3, shade=0.3), varied_scene(panes=3, sun=True, shade=0.8),
                  varied_scene(panes=1, lights=1, shade=0.1)):
        new = tools["compiled"](lambda scene=scene: tools["render"](template, scene))
        assert new == [], [k["hash"] for k in new]
    assert template.rebuilds == rebuilds


def test_a_scene_beyond_the_layout_grows_the_template_and_renders_right(tools):
    template = tools["Template"]()
    tools["render"](template, varied_scene(panes=1))
    before = template.rebuilds
    bigger = varied_scene(panes=6, lights=5, sun=True)
    image = tools["render"](template, bigger)
    assert template.rebuilds == before + 1
    np.testing.assert_array_equal(image, tools["one_off"](bigger))


def test_a_smooth_slab_face_reflects_what_one_interface_of_its_ior_does():
    from synthglass.render.scene_spec import face_ior

    def single(n):
        return ((n - 1.0) / (n + 1.0)) ** 2

    for ior in np.linspace(1.3, 2.8, 61):
        sheet = single(face_ior(ior))
        assert 2.0 * sheet / (1.0 + sheet) == pytest.approx(single(ior), rel=1e-9)
