from __future__ import annotations

import math

import numpy as np

from navigator.geometry.camera import Intrinsics, PinholeCamera
from navigator.geometry.frames import RigidTransform
from navigator.geometry.render import Barrel, GroundScene, PaintedLine, render_frame

CAMERA = PinholeCamera(
    "cam",
    Intrinsics(640, 480, 500.0, 500.0, 319.5, 239.5),
    RigidTransform.from_xyz_rpy(0.0, 0.0, 1.8, 0.0, math.radians(30.0), 0.0),
)


def pixel_of(x: float, y: float, z: float = 0.0) -> tuple[int, int]:
    pixels, valid = CAMERA.pixel_from_base([[x, y, z]])
    assert valid[0]
    return round(float(pixels[0, 0])), round(float(pixels[0, 1]))


def test_rendering_puts_paint_barrels_grass_and_sky_where_they_are() -> None:
    scene = GroundScene(
        lines=(PaintedLine(((1.0, 0.5), (8.0, 0.5)), width=0.3),),
        barrels=(Barrel(4.0, -1.0),),
        noise=0.0,
    )
    image = render_frame(CAMERA, scene, np.random.default_rng(0))
    u, v = pixel_of(3.0, 0.5)
    np.testing.assert_array_equal(image[v, u], scene.paint_bgr)
    u, v = pixel_of(3.0, -0.3)
    np.testing.assert_array_equal(image[v, u], scene.grass_bgr)
    u, v = pixel_of(4.0 - 0.3, -1.0, 0.05)  # the barrel's lowest band, facing the camera
    np.testing.assert_array_equal(image[v, u], scene.orange_bgr)
    u, v = pixel_of(4.0 - 0.3, -1.0, 0.22)  # the band above it is white
    np.testing.assert_array_equal(image[v, u], scene.white_bgr)
    assert (image == scene.sky_bgr).all(axis=2).sum() == 0  # 30 deg down: no sky in view
    level = PinholeCamera(
        "level", CAMERA.intrinsics, RigidTransform.from_xyz_rpy(0, 0, 1.8, 0, 0.1, 0)
    )
    above = render_frame(level, scene, np.random.default_rng(0))
    # the horizon of a camera pitched 0.1 rad down is at row 239.5 - 500 tan(0.1) = 189.3
    np.testing.assert_array_equal(above[185, 320], scene.sky_bgr)
    np.testing.assert_array_equal(above[194, 20], scene.grass_bgr)


def test_noise_comes_from_the_generator() -> None:
    scene = GroundScene()
    a = render_frame(CAMERA, scene, np.random.default_rng(5))
    b = render_frame(CAMERA, scene, np.random.default_rng(5))
    c = render_frame(CAMERA, scene, np.random.default_rng(6))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
