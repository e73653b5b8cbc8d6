"""Image sizes MuJoCo cannot render (or the pipeline read) are refused before rendering, with the limit.

A 20000 x 20 image failed in MuJoCo's renderer and was reported as the OpenGL backend's failure
("MuJoCo off-screen rendering failed with MUJOCO_GL='egl': FatalError: Offscreen framebuffer
is not complete, error 0x8cd6").
"""

from __future__ import annotations

import math
import os

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

from conftest import assert_refused


# ----------------------------------------------------------------------------- the camera

_GL = ("the largest off-screen framebuffer side OpenGL gives MuJoCo (GL_MAX_RENDERBUFFER_SIZE on Mesa's "
       "EGL/OSMesa; the model's offwidth/offheight follow the image size)")


@pytest.mark.parametrize("size, message", [
    ((20000, 20), f"image_size_px = (20000, 20) px: the width 20000 px is above 16384 px, {_GL}"),
    ((800, 60000), f"image_size_px = (800, 60000) px: the height 60000 px is above 16384 px, {_GL}"),
    ((4000, 20), "image_size_px = (4000, 20) px: the aspect ratio 200:1 is beyond 8:1 (MuJoCo's field of view is "
                 "the vertical one: a 40 deg camera spans 142 deg across at 8:1)"),
    ((8, 8), "image_size_px = (8, 8) px: the width 8 px is below 16 px, too small to find the ball or the mat's "
             "fiducials in"),
], ids=["too-wide", "too-tall", "aspect", "too-small"])
def test_an_image_mujoco_cannot_render_is_refused_before_mujoco_is_loaded(monkeypatch, size, message):
    # 20000 x 20 failed in MuJoCo's renderer as "MuJoCo off-screen rendering failed with
    # MUJOCO_GL='egl': FatalError: Offscreen framebuffer is not complete"
    from dmpmanifold.tasks.throw.cell import sim as cell_sim
    from dmpmanifold.tasks.throw.engine import sim

    def no_mujoco(*args, **kw):
        raise AssertionError("MuJoCo was loaded before the image size was checked")

    monkeypatch.setattr(sim, "_import_mujoco", no_mujoco)
    monkeypatch.setattr(cell_sim, "_import_mujoco", no_mujoco)
    assert_refused(lambda: sim.EngineThrow(image_size_px=size), message)
    assert_refused(lambda: cell_sim.CellThrow(image_size_px=size), message)
    monkeypatch.setattr(sim, "_engine", no_mujoco)
    assert_refused(lambda: sim.simulate_engine_throws([0.6], [0.0], [0.9], render=True, image_size_px=size), message)


def test_the_test_scene_refuses_such_an_image_before_rendering(monkeypatch):
    pytest.importorskip("mujoco")
    from dmpmanifold.tasks.throw.vision import synthetic

    def no_renderer(*args, **kw):
        raise AssertionError("a renderer was made before the image size was checked")

    monkeypatch.setattr(synthetic, "_make_renderer", no_renderer)
    assert_refused(lambda: synthetic.MujocoTestScene(width_px=20000, height_px=20),
             f"(width_px, height_px) = (20000, 20) px: the width 20000 px is above 16384 px, {_GL}")
    assert_refused(lambda: synthetic.render_overhead(None, None, "overhead", 20000, 20),
             f"(width, height) = (20000, 20) px: the width 20000 px is above 16384 px, {_GL}")


def test_the_sizes_in_use_pass():
    from dmpmanifold.tasks.throw.engine.sim import check_image_size
    from dmpmanifold.tasks.throw.vision.camera import MAX_ASPECT_RATIO, OVERHEAD_SIZE_PX

    for size in (OVERHEAD_SIZE_PX, (640, 480), (1280, 960), (16384, 2048), (16, 16)):
        assert check_image_size(size) == size
    assert math.isclose(math.degrees(2 * math.atan(MAX_ASPECT_RATIO * math.tan(math.radians(20.0)))), 142, abs_tol=0.5)
