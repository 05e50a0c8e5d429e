"""The package's images and numbers against the command line's: PFM bytes,
PNG codes, term images, explain, fit-ambient — and against the equations."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import illume
from conftest import SCENES, read_pfm, read_png, run_cli

SIZE = ["--width", "96", "--height", "72"]
CASES = [
    ("default.toml", "raster", []),
    ("default.toml", "trace", []),
    ("spheres.toml", "raster", ["--samples", "4"]),
    ("spheres.toml", "trace", ["--samples", "4", "--shading", "gouraud"]),
    ("mirror.toml", "trace", []),
    ("depth_cue.toml", "raster", ["--shading", "flat"]),
    ("attenuation.toml", "trace", []),
    ("room.toml", "raster", []),
]


def kwargs_of(flags):
    out = {}
    for flag, value in zip(flags[::2], flags[1::2]):
        key = flag[2:].replace("-", "_")
        out[key] = int(value) if value.isdigit() else value
    return out


@pytest.mark.parametrize("name,backend,flags", CASES)
def test_image_is_the_pfm_bit_for_bit(tmp, name, backend, flags):
    out = tmp / "cli.pfm"
    run_cli("render", SCENES / name, "--backend", backend, *SIZE, *flags, "-o", out)
    scene = illume.Scene.load(SCENES / name)
    r = illume.render(scene, backend=backend, width=96, height=72, **kwargs_of(flags))
    expected = read_pfm(out)
    assert r.image.dtype == np.float32
    assert r.image.shape == (72, 96, 3)
    assert r.image.tobytes() == np.ascontiguousarray(expected).tobytes()


@pytest.mark.parametrize("encoding", ["linear", "srgb"])
def test_uint8_is_the_png_and_save_writes_the_cli_bytes(tmp, encoding):
    srgb = ["--srgb"] if encoding == "srgb" else []
    out = tmp / "cli.png"
    run_cli("render", SCENES / "spheres.toml", *SIZE, *srgb, "-o", out)
    scene = illume.Scene.load(SCENES / "spheres.toml")
    r = illume.render(scene, width=96, height=72, srgb=encoding == "srgb")
    assert np.array_equal(r.to_uint8(), read_png(out))
    mine = tmp / "py.png"
    r.save(mine)
    assert mine.read_bytes() == out.read_bytes()
    # to_uint8 with the other encoding gives the other PNG's codes.
    other = "linear" if encoding == "srgb" else "srgb"
    out2 = tmp / "other.png"
    run_cli("render", SCENES / "spheres.toml", *SIZE, *(["--srgb"] if other == "srgb" else []), "-o", out2)
    assert np.array_equal(r.to_uint8(other), read_png(out2))


def test_save_writes_every_format_and_the_term_images(tmp):
    scene = illume.Scene.load(SCENES / "default.toml")
    run_cli("render", SCENES / "default.toml", *SIZE, "--aov", "diffuse,depth", "-o", tmp / "cli.pfm")
    r = illume.render(scene, width=96, height=72, aovs=["diffuse", "depth"])
    assert sorted(r.terms) == ["depth", "diffuse"]
    assert r.terms["diffuse"].shape == (72, 96, 3)
    assert r.terms["depth"].shape == (72, 96)
    cli_diffuse = read_pfm(tmp / "cli.diffuse.pfm")
    assert r.terms["diffuse"].tobytes() == np.ascontiguousarray(cli_diffuse).tobytes()
    assert np.array_equal(r.terms["depth"], read_pfm(tmp / "cli.depth.pfm")[:, :, 0])
    r.save(tmp / "py.pfm")
    for suffix in ("pfm", "diffuse.pfm", "depth.pfm"):
        assert (tmp / f"py.{suffix}").read_bytes() == (tmp / f"cli.{suffix}").read_bytes(), suffix
    r.save(tmp / "py.exr")
    assert (tmp / "py.exr").read_bytes()[:4] == b"\x76\x2f\x31\x01"  # OpenEXR's magic number
    with pytest.raises(KeyError, match="albedo"):
        r.terms["albedo"]
    with pytest.raises(illume.InputError, match="image format"):
        r.save(tmp / "py.bmp")


def test_save_to_an_unwritable_place_is_a_resource_error(tmp):
    r = illume.render(illume.Scene.default(), width=16, height=9)
    with pytest.raises(illume.ResourceError) as e:
        r.save(tmp / "no" / "such" / "folder" / "x.png")
    assert e.value.file.endswith("x.png")
    assert e.value.fix
    assert not list(tmp.iterdir())


def test_the_default_scene_renders_as_illume_render_does(tmp):
    run_cli("render", *SIZE, "-o", tmp / "d.pfm")
    r = illume.render(illume.Scene.default(), width=96, height=72)
    assert r.image.tobytes() == np.ascontiguousarray(read_pfm(tmp / "d.pfm")).tobytes()


def test_explain_is_the_cli_json_and_rgb8_is_the_pixel():
    scene = illume.Scene.load(SCENES / "spheres.toml")
    r = illume.render(scene, width=96, height=72, samples=4)
    codes = r.to_uint8()
    for x, y in [(48, 36), (10, 60), (70, 20)]:
        e = illume.explain(scene, x, y, width=96, height=72, samples=4)
        assert e["pixel"] == [x, y]
        assert e["rgb8"] == codes[y, x].tolist()
        cli = json.loads(
            run_cli("explain", SCENES / "spheres.toml", "--pixel", f"{x},{y}", "--json", *SIZE, "--samples", "4").stdout
        )
        assert e == cli
    with pytest.raises(illume.InputError, match="outside"):
        illume.explain(scene, 96, 0, width=96, height=72)


def test_a_lambert_pixel_matches_the_equation():
    # A plane facing +z at z = 0, a point light on the axis at distance d with
    # 1/d² attenuation, seen straight on: I = I_a k_a O_d + f_att I_p k_d O_d (N·L).
    d, ia, ka, kd, ip = 2.0, 0.1, 0.3, 0.7, 1.5
    scene = illume.Scene.from_dict(
        {
            "image": {"width": 33, "height": 33},
            "camera": {"eye": [0, 0, 5], "target": [0, 0, 0], "fov": 20},
            "ambient": {"intensity": ia},
            "lights": [{"position": [0, 0, d], "intensity": ip, "attenuation": "inverse-square"}],
            "materials": {"m": {"color": [1, 0.5, 0.25], "ka": ka, "kd": kd}},
            "objects": [{"plane": {"point": [0, 0, 0], "normal": [0, 0, 1]}, "material": "m"}],
        }
    )
    for backend in ("raster", "trace"):
        r = illume.render(scene, backend=backend)
        centre = r.image[16, 16]
        for c, od in enumerate([1, 0.5, 0.25]):
            expected = ia * ka * od + ip / d**2 * kd * od * 1.0
            assert math.isclose(centre[c], expected, rel_tol=1e-5), (backend, c, centre[c], expected)
        assert np.all(r.image >= 0) and np.all(np.isfinite(r.image))


def test_both_backends_agree_on_the_default_scene():
    scene = illume.Scene.default()
    a = illume.render(scene, width=96, height=72, backend="raster").to_uint8().astype(int)
    b = illume.render(scene, width=96, height=72, backend="trace").to_uint8().astype(int)
    # The backends agree to the last code except on a few silhouette pixels.
    assert np.mean(np.abs(a - b) > 1) < 0.02


def test_stats_and_repr_png():
    r = illume.render(illume.Scene.default(), width=32, height=18)
    s = r.stats
    assert (s["width"], s["height"], s["backend"]) == (32, 18, "raster")
    assert s["triangles"] > 1000 and s["seconds"] > 0
    png = r._repr_png_()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"


def test_render_settings_are_checked():
    scene = illume.Scene.default()
    with pytest.raises(illume.InputError, match="samples"):
        illume.render(scene, samples=0)
    with pytest.raises(illume.InputError, match="unknown variant"):
        illume.render(scene, backend="opengl")
    with pytest.raises(illume.InputError, match="unknown field"):
        illume.render(scene, sampels=4)


def test_fit_ambient_is_the_cli_fit(tmp):
    csv = SCENES / "room_samples.csv"
    for fit in ("linear", "quadratic"):
        text = run_cli("fit-ambient", csv, "--fit", fit).stdout
        line = next(l for l in text.splitlines() if l.startswith("field"))
        f = illume.fit_ambient(csv, fit=fit)
        for channel in "rgb":
            start = line.index(f"{channel} = [") + 5
            cli = [float(v) for v in line[start : line.index("]", start)].split(",")]
            assert np.allclose(f.coefficients[channel], cli, rtol=0, atol=0), channel
        assert len(f.coefficients["r"]) == (4 if fit == "linear" else 10)
        assert f.residuals.shape == (f.count, 3)
        assert np.allclose(np.sqrt(np.mean(f.residuals**2, axis=0)), f.rms, rtol=1e-3, atol=1e-6)
        # From an array: the same fit.
        rows = illume._render._read_csv(str(csv))
        g = illume.fit_ambient(rows, fit=fit)
        assert g.coefficients == f.coefficients
    scene = illume.Scene.load(SCENES / "room.toml")
    scene.ambient = f.ambient
    assert scene.ambient.field["r"] == f.coefficients["r"]
    with pytest.raises(illume.InputError):
        illume.fit_ambient(np.zeros((3, 6)), fit="quadratic")
    with pytest.raises(illume.InputError, match="fit"):
        illume.fit_ambient(rows, fit="cubic")
