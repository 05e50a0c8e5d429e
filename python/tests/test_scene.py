"""illume.Scene: attributes checked as the scene file is checked, errors with
file, line and fix, meshes from numpy and trimesh, pickling, the GIL and Ctrl-C."""

from __future__ import annotations

import os
import pickle
import signal
import subprocess
import sys
import threading
import time
import warnings

import numpy as np
import pytest

import illume
from conftest import REPO, SCENES, cli_error, read_pfm, run_cli

BASE = """
[image]
width = 48
height = 36
[camera]
eye = [0, 1, 5]
target = [0, 0.5, 0]
[[lights]]
position = [2, 3, 4]
[materials.gold]
color = [1, 0.8, 0.3]
ks = 0.5
[[objects]]
sphere = { center = [0, 0.5, 0], radius = 1 }
material = "gold"
"""

# (key path as the scene file writes it, a bad value as TOML, the same as Python)
BAD = [
    ("materials.gold", "ks", "3.0", 3.0),
    ("materials.gold", "kd", "-0.5", -0.5),
    ("materials.gold", "color", "[1, 2, 0]", [1, 2, 0]),
    ("materials.gold", "shininess", "-1.0", -1.0),
    ("materials.gold", "specular", '"torrance"', "torrance"),
    ("materials.gold", "colour", "[1, 1, 1]", [1, 1, 1]),
    ("image", "width", "0", 0),
    ("image", "samples", "1000", 1000),
    ("image", "background", "[-1, 0, 0]", [-1, 0, 0]),
    ("camera", "fov", "190.0", 190.0),
    ("camera", "near", "-1.0", -1.0),
    ("render", "shading", '"toon"', "toon"),
    ("render", "max_depth", "99", 99),
    ("ambient", "intensity", "-0.2", -0.2),
]


def with_value(table: str, key: str, toml_value: str) -> str:
    """BASE with `key = value` set in `[table]` (added when the table is absent)."""
    header = f"[{table}]\n"
    if header not in BASE:
        return BASE + f"\n{header}{key} = {toml_value}\n"
    before, after = BASE.split(header, 1)
    body, rest = (after.split("\n[", 1) + [""])[:2]
    lines = [l for l in body.splitlines() if not l.startswith(f"{key} =")]
    body = "\n".join([f"{key} = {toml_value}", *lines])
    return before + header + body + ("\n[" + rest if rest else "\n")


@pytest.mark.parametrize("table,key,toml_value,value", BAD)
def test_every_setter_refuses_what_the_scene_file_refuses_with_its_message(tmp, table, key, toml_value, value):
    path = tmp / "bad.toml"
    path.write_text(with_value(table, key, toml_value))
    cli = cli_error("render", path, "-o", tmp / "x.png")
    scene = illume.Scene.from_toml(BASE)
    before = scene.to_toml()
    target = scene.materials["gold"] if table == "materials.gold" else getattr(scene, table)
    with pytest.raises((illume.InputError, AttributeError)) as e:
        setattr(target, key, value)
    if isinstance(e.value, AttributeError):
        # A key the format does not have: refused before the scene is built, naming the keys.
        assert "no key" in str(e.value) and "unknown field" in cli["message"]
    else:
        assert e.value.message == cli["message"]
        assert e.value.fix == cli["fix"]
        assert e.value.key is not None and key in e.value.key
        assert e.value.file is None and e.value.line is None
    assert scene.to_toml() == before, "a refused assignment leaves the scene unchanged"
    # And the Scene.load of that file raises the same error with its file and line.
    with pytest.raises(illume.InputError) as loaded:
        illume.Scene.load(path)
    assert loaded.value.message == cli["message"]
    assert loaded.value.file == str(path)
    assert loaded.value.line == cli["line"]


def test_values_read_back_with_their_defaults():
    scene = illume.Scene.from_toml(BASE)
    gold = scene.materials["gold"]
    assert gold.ks == 0.5 and gold.kd == 0.8 and gold.shininess == 32.0
    gold.ks = 0.3
    assert scene.materials["gold"].ks == 0.3
    scene.lights[0].position = (1, 2, 3)
    assert scene.lights[0].position == [1, 2, 3]
    assert scene.image.width == 48 and scene.image.encoding == "linear"
    assert scene.camera.fov == 45.0 and scene.camera.eye == [0.0, 1.0, 5.0]
    assert scene.render.backend == "raster" and scene.render.max_depth == 4
    assert scene.ambient.intensity == 0.2
    assert scene.depth_cue is None
    scene.depth_cue = {"front": 2.0, "back": 9.0}
    assert scene.depth_cue.back == 9.0 and scene.depth_cue.curve == "linear"
    del scene.materials["gold"].ks
    assert scene.materials["gold"].ks == 0.0
    with pytest.raises(KeyError, match="silver"):
        scene.materials["silver"]
    with pytest.raises(IndexError):
        scene.lights[3]
    scene.lights.append({"kind": "directional", "direction": [0, -1, 0], "intensity": 0.5})
    assert len(scene.lights) == 2 and scene.lights[1].kind == "directional"
    assert "ks" not in illume.Scene.from_toml(scene.to_toml()).materials["gold"].to_dict()


def test_an_assignment_changes_the_image_as_the_same_file_does(tmp):
    scene = illume.Scene.from_toml(BASE)
    scene.materials["gold"].ks = 0.9
    scene.lights[0].position = (-2, 3, 4)
    path = tmp / "edited.toml"
    path.write_text(scene.to_toml())
    run_cli("render", path, "-o", tmp / "cli.pfm")
    assert illume.render(scene).image.tobytes() == np.ascontiguousarray(read_pfm(tmp / "cli.pfm")).tobytes()


def test_defaults_in_the_table_are_the_scene_files():
    # Setting every listed default explicitly changes no pixel.
    from illume._scene import _DEFAULTS

    plain = illume.Scene.from_toml(BASE)
    explicit = illume.Scene.from_toml(BASE)
    given = plain.materials["gold"].to_dict()
    for key, value in _DEFAULTS["materials"].items():
        if value is not None and key not in given:
            explicit.materials["gold"][key] = value
    given = plain.lights[0].to_dict()
    for key, value in _DEFAULTS["lights"].items():
        # The cone keys belong to spot lights only.
        if value is not None and key not in given and key not in ("inner_cone", "exponent"):
            explicit.lights[0][key] = value
    explicit.ambient.intensity = _DEFAULTS["ambient"]["intensity"]
    a = illume.render(plain, backend="trace").image
    b = illume.render(explicit, backend="trace").image
    assert a.tobytes() == b.tobytes()


def test_load_errors_carry_file_line_and_fix(tmp):
    path = tmp / "broken.toml"
    path.write_text(BASE.replace('material = "gold"', 'material = "silver"'))
    with pytest.raises(illume.InputError) as e:
        illume.Scene.load(path)
    err = e.value
    assert isinstance(err, illume.Error) and isinstance(err, ValueError)
    assert err.file == str(path)
    assert err.line == BASE.splitlines().index('material = "gold"') + 1
    assert "silver" in err.message and "gold" in err.fix
    assert str(err).startswith(f"{path}:{err.line}: ")
    assert pickle.loads(pickle.dumps(err)).line == err.line
    with pytest.raises(illume.InputError) as missing:
        illume.Scene.load(tmp / "nothing.toml")
    assert missing.value.file.endswith("nothing.toml") and missing.value.fix


def test_a_repaired_file_warns_through_the_warnings_module(tmp):
    (tmp / "m.obj").write_text("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl red\nf 1 2 3\n")
    (tmp / "m.mtl").write_text("newmtl red\nKd 1 0 0\nKa 20 20 20\n")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        scene = illume.Scene.load(tmp / "m.obj")
    said = [w for w in caught if issubclass(w.category, illume.IllumeWarning)]
    assert said, "the MTL's Ka 20 is repaired with a warning"
    assert "m.mtl" in str(said[0].message)
    assert scene.warnings


def square():
    vertices = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0], [0, 0, 0.5]], dtype=np.float32)
    faces = np.array([[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]], dtype=np.uint32)
    return vertices, faces


def write_ply(path, vertices, faces):
    lines = ["ply", "format ascii 1.0", f"element vertex {len(vertices)}", "property float x", "property float y", "property float z"]
    lines += [f"element face {len(faces)}", "property list uchar int vertex_indices", "end_header"]
    lines += [" ".join(repr(float(c)) for c in v) for v in vertices]
    lines += ["3 " + " ".join(str(int(i)) for i in f) for f in faces]
    path.write_text("\n".join(lines) + "\n")


def test_add_mesh_equals_the_same_mesh_from_a_file(tmp):
    vertices, faces = square()
    write_ply(tmp / "pyramid.ply", vertices, faces)
    text = BASE.replace('sphere = { center = [0, 0.5, 0], radius = 1 }', 'mesh = "pyramid.ply"\ntransform = { rotate_x = -30 }')
    from_file = illume.Scene.from_toml(text, base=tmp)
    in_memory = illume.Scene.from_toml(BASE.split("[[objects]]")[0])
    index = in_memory.add_mesh(vertices, faces, material="gold", transform={"rotate_x": -30})
    assert index == 0
    for backend in ("raster", "trace"):
        for shading in ("flat", "gouraud", "phong"):
            a = illume.render(from_file, backend=backend, shading=shading).image
            b = illume.render(in_memory, backend=backend, shading=shading).image
            assert a.tobytes() == b.tobytes(), (backend, shading)
    assert in_memory.triangle_count == 4


def test_add_mesh_refuses_what_cannot_be_drawn():
    scene = illume.Scene.from_toml(BASE)
    vertices, faces = square()
    with pytest.raises(illume.InputError, match="face 1 uses vertex 9"):
        scene.add_mesh(vertices, np.array([[0, 1, 2], [0, 1, 9]]))
    with pytest.raises(illume.InputError, match=r"\(N, 3\)"):
        scene.add_mesh(vertices[:, :2], faces)
    with pytest.raises(illume.InputError, match="not defined"):
        scene.add_mesh(vertices, faces, material="silver")
    bad = vertices.copy()
    bad[4, 2] = np.nan
    with pytest.raises(illume.InputError, match="not finite"):
        scene.add_mesh(bad, faces)
    assert len(scene.objects) == 1, "refused meshes are not added"


def test_add_trimesh_is_add_mesh_of_its_arrays():
    trimesh = pytest.importorskip("trimesh", reason="trimesh is installed with the test extras")
    mesh = trimesh.creation.icosphere(subdivisions=2, radius=0.8)
    a = illume.Scene.from_toml(BASE.split("[[objects]]")[0])
    a.add_trimesh(mesh, material="gold")
    b = illume.Scene.from_toml(BASE.split("[[objects]]")[0])
    b.add_mesh(mesh.vertices, mesh.faces, material="gold")
    assert illume.render(a).image.tobytes() == illume.render(b).image.tobytes()
    assert a.triangle_count == len(mesh.faces)


def test_a_scene_pickles_with_its_meshes():
    scene = illume.Scene.from_toml(BASE)
    vertices, faces = square()
    scene.add_mesh(vertices + [0, 0, 1.5], faces, material="gold")
    scene.materials["gold"].ks = 0.7
    copy = pickle.loads(pickle.dumps(scene))
    assert copy.to_toml() == scene.to_toml()
    assert illume.render(copy).image.tobytes() == illume.render(scene).image.tobytes()
    mesh_scene = illume.Scene.load(SCENES / "models" / "cube.obj")
    mesh_scene.image.width = 40
    again = pickle.loads(pickle.dumps(mesh_scene))
    assert again.image.width == 40
    assert illume.render(again).image.tobytes() == illume.render(mesh_scene).image.tobytes()


def _render_pickled(scene):
    return illume.render(scene).image.tobytes()


def test_a_scene_renders_in_worker_processes():
    import multiprocessing

    scene = illume.Scene.from_toml(BASE)
    vertices, faces = square()
    scene.add_mesh(vertices, faces, material="gold")
    with multiprocessing.get_context("spawn").Pool(2) as pool:
        images = pool.map(_render_pickled, [scene, scene])
    assert images[0] == images[1] == illume.render(scene).image.tobytes()


def test_rendering_releases_the_gil():
    scene = illume.Scene.default()
    ticks = []
    stop = threading.Event()

    def count():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    started = time.perf_counter()
    r = illume.render(scene, width=960, height=540, samples=4)
    ended = time.perf_counter()
    stop.set()
    t.join()
    during = [x for x in ticks if started < x < ended]
    # The other thread kept running: ticks all through the render (with the
    # GIL held there would be none), never a gap of most of it — loosely, as
    # other tests may load both cores meanwhile.
    assert len(during) >= 5, f"{len(during)} ticks in a {ended - started:.2f} s render"
    gaps = np.diff([started, *during, ended])
    assert gaps.max() < 0.6 * (ended - started), (gaps.max(), ended - started)
    assert r.image.shape == (540, 960, 3)


def test_ctrl_c_interrupts_a_long_render():
    # A real SIGINT to a Python process rendering a scene that takes many seconds.
    code = r"""
import illume, os, signal, threading, time, sys
scene = illume.Scene.default()
threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
t = time.perf_counter()
try:
    illume.render(scene, width=3840, height=2160, samples=64, backend="trace")
    print("finished", time.perf_counter() - t)
except KeyboardInterrupt:
    print("interrupted", time.perf_counter() - t)
"""
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    word, seconds = p.stdout.split()
    assert word == "interrupted"
    assert float(seconds) < 0.5 + 0.5, f"KeyboardInterrupt came {seconds} s after the start (SIGINT at 0.5 s)"


def test_progress_is_reported():
    seen = []
    illume.render(illume.Scene.default(), width=640, height=360, progress=lambda done, total: seen.append((done, total)))
    assert seen and seen[-1][0] == seen[-1][1] > 0
    assert all(a[0] <= b[0] for a, b in zip(seen, seen[1:]))


def test_a_mesh_file_on_its_own_renders_as_illume_render_frames_it(tmp):
    vertices, faces = square()
    write_ply(tmp / "pyramid.ply", vertices, faces)
    run_cli("render", tmp / "pyramid.ply", "--width", "64", "--height", "48", "--shading", "flat", "-o", tmp / "cli.pfm")
    scene = illume.Scene.load(tmp / "pyramid.ply")
    scene.render.shading = "flat"
    r = illume.render(scene, width=64, height=48)
    assert r.image.tobytes() == np.ascontiguousarray(read_pfm(tmp / "cli.pfm")).tobytes()
    with pytest.raises(illume.InputError, match="mesh file"):
        scene.lights.append({"position": [0, 1, 0]})


def test_from_dict_and_to_toml_round_trip():
    d = {
        "image": {"width": 40, "height": 30},
        "lights": [{"position": [1, 2, 3]}],
        "materials": {"red": {"color": (1, 0, 0)}},
        "objects": [{"sphere": {"center": np.array([0, 0.5, 0]), "radius": 1.0}, "material": "red"}],
    }
    scene = illume.Scene.from_dict(d)
    again = illume.Scene.from_toml(scene.to_toml())
    assert illume.render(scene).image.tobytes() == illume.render(again).image.tobytes()
    assert scene.to_dict()["materials"]["red"]["color"] == [1, 0, 0]
    with pytest.raises(illume.InputError, match="unknown field"):
        illume.Scene.from_dict({"imgae": {}})


def test_changes_that_keep_the_objects_render_as_a_fresh_load():
    # Camera, light, image, render, ambient and depth-cue changes reuse the
    # built meshes; the image must be the one the same document gives loaded afresh.
    scene = illume.Scene.default()
    vertices, faces = square()
    scene.add_mesh(vertices * 0.5 + [2.5, 0.5, 1.0], faces, material="gold")
    scene.camera.eye = (1.0, 2.0, 7.0)
    scene.lights[0].intensity = [0.5, 0.6, 0.7]
    scene.lights.append({"position": [0, 5, 0], "intensity": 0.3})
    scene.image.samples = 4
    scene.render.shading = "gouraud"
    scene.ambient = 0.1
    scene.depth_cue = {"front": 3.0, "back": 12.0, "color": [0.2, 0.2, 0.3]}
    fresh = pickle.loads(pickle.dumps(scene))  # rebuilt from its TOML and arrays
    for backend in ("raster", "trace"):
        a = illume.render(scene, width=96, height=54, backend=backend).image
        b = illume.render(fresh, width=96, height=54, backend=backend).image
        assert a.tobytes() == b.tobytes(), backend
    # A refused camera value is refused as before.
    with pytest.raises(illume.InputError, match="near"):
        scene.camera.near = -1.0


def test_a_later_chdir_does_not_move_the_meshes(tmp, monkeypatch):
    vertices, faces = square()
    write_ply(tmp / "pyramid.ply", vertices, faces)
    (tmp / "s.toml").write_text(BASE.replace('sphere = { center = [0, 0.5, 0], radius = 1 }', 'mesh = "pyramid.ply"'))
    monkeypatch.chdir(tmp)
    scene = illume.Scene.load("s.toml")
    relative = illume.Scene.from_toml((tmp / "s.toml").read_text(), base=".")
    monkeypatch.chdir(REPO)
    scene.materials["gold"].ks = 0.2  # rebuilt: the mesh is found where it was
    relative.materials["gold"].ks = 0.2
    assert illume.render(scene).image.tobytes() == illume.render(relative).image.tobytes()
