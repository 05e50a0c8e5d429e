#!/usr/bin/env python3
"""illume from Python against the illume command line and pyrender (OSMesa,
Mesa's llvmpipe) on the same mesh, view and image size, in one run.

Cases:
  frame       the mesh at 1920×1080, median frame time over --repeat renders:
              `illume render MESH --repeat N --stats` (its render stage), illume.render
              from Python (the scene loaded once), pyrender's OffscreenRenderer.render
              (the mesh uploaded once; colour and depth read back).
  thumbnails  --count 64×64 thumbnails of the mesh turning about the vertical axis:
              `illume batch` of one {"mesh": ..., "views": count} line (wall time of
              the process), a Python loop over an in-memory mesh (illume.Scene.add_mesh
              once, the camera moved per view), and pyrender's loop (camera pose per view).

Prints one JSON object per measurement and a summary of the ratios. Usage:
  PYOPENGL_PLATFORM=osmesa python bench/python_peers.py --mesh ../shared/data/models/stanford-dragon/dragon.ply
(needs `pip install ./python trimesh`, and for the peer `pip install pyrender` and libosmesa6).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]


def emit(**record):
    print(json.dumps(record), flush=True)
    return record


def binary() -> str:
    for profile in ("dist", "release"):
        p = REPO / "target" / profile / "illume"
        if p.exists():
            return str(p)
    raise SystemExit("build illume first: cargo build --profile dist (or --release)")


def illume_frame(mesh: str, width: int, height: int, repeat: int):
    import illume

    scene = illume.Scene.load(mesh)
    illume.render(scene, width=width, height=height)  # warm: page in, thread pool
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        r = illume.render(scene, width=width, height=height)
        times.append(time.perf_counter() - t)
    return statistics.median(times), r


def cli_frame(mesh: str, width: int, height: int, repeat: int):
    out = Path(tempfile.mkdtemp()) / "frame.png"
    p = subprocess.run(
        [binary(), "render", mesh, "--width", str(width), "--height", str(height), "--repeat", str(repeat), "--stats", "-q", "-o", str(out)],
        capture_output=True,
        text=True,
        check=True,
    )
    # --stats: "render  123.4 ms" (the median of --repeat frames).
    m = re.search(r"render\s+([\d.]+)\s*(ms|s)\b", p.stderr + p.stdout)
    if not m:
        raise SystemExit(f"no render time in illume --stats:\n{p.stderr}")
    value = float(m.group(1))
    return value / 1000 if m.group(2) == "ms" else value


def pyrender_setup(mesh_path: str, width: int, height: int):
    os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")
    if not hasattr(np, "infty"):  # pyrender 0.1.45 still says np.infty (gone in numpy 2)
        np.infty = np.inf
    import pyrender
    import trimesh

    # process=False keeps the file's vertices, as illume reads them.
    tm = trimesh.load(mesh_path, force="mesh", process=False)
    scene = pyrender.Scene(bg_color=[0.1, 0.1, 0.12, 1.0], ambient_light=[0.18, 0.18, 0.2])
    scene.add(pyrender.Mesh.from_trimesh(tm, smooth=True))
    renderer = pyrender.OffscreenRenderer(width, height)
    return pyrender, tm, scene, renderer


def look_at(eye, target, up=(0.0, 1.0, 0.0)):
    eye, target, up = (np.asarray(v, dtype=np.float64) for v in (eye, target, up))
    z = eye - target
    z /= np.linalg.norm(z)
    x = np.cross(up, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = x, y, z, eye
    return m


def pyrender_frame(mesh: str, width: int, height: int, repeat: int, eye, target, fov_deg: float):
    pyrender, _tm, scene, renderer = pyrender_setup(mesh, width, height)
    pose = look_at(eye, target)
    cam = scene.add(pyrender.PerspectiveCamera(yfov=math.radians(fov_deg), aspectRatio=width / height), pose=pose)
    # Two directional lights, as illume's mesh scenes have (the cost does not depend on their direction).
    scene.add(pyrender.DirectionalLight(color=[0.95, 0.88, 0.78], intensity=math.pi), pose=pose)
    scene.add(pyrender.DirectionalLight(color=[0.28, 0.34, 0.45], intensity=math.pi), pose=pose)
    renderer.render(scene)
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        color, depth = renderer.render(scene)
        times.append(time.perf_counter() - t)
    renderer.delete()
    return statistics.median(times), color


def thumbnails_batch(mesh: str, count: int, size: int):
    d = Path(tempfile.mkdtemp())
    manifest = d / "jobs.jsonl"
    manifest.write_text(json.dumps({"mesh": str(Path(mesh).resolve()), "views": count, "width": size, "height": size}) + "\n")
    t = time.perf_counter()
    subprocess.run([binary(), "batch", str(manifest), "--out", str(d / "out"), "--force"], capture_output=True, check=True)
    return time.perf_counter() - t


def thumbnails_python(mesh: str, count: int, size: int):
    """An in-memory mesh (no file per view), the camera moved about it."""
    import illume
    import trimesh

    t0 = time.perf_counter()
    tm = trimesh.load(mesh, force="mesh", process=False)
    framed = illume.Scene.load(mesh)  # illume's own framing, for the same views as batch
    framed.image.width = size
    framed.image.height = size
    eye = np.array(framed.camera.eye)
    target = np.array(framed.camera.target)
    scene = illume.Scene.from_dict(
        {
            "image": {"width": size, "height": size, "background": framed.image.background},
            "camera": {"eye": eye.tolist(), "target": target.tolist(), "fov": framed.camera.fov, "near": framed.camera.near, "far": framed.camera.far},
            "render": {"cull_backfaces": False},
            "ambient": {"intensity": [0.18, 0.18, 0.2]},
            "lights": [
                {"kind": "directional", "direction": [-0.5, -1.0, -0.6], "intensity": [0.95, 0.88, 0.78]},
                {"kind": "directional", "direction": [0.8, -0.15, -0.6], "intensity": [0.28, 0.34, 0.45]},
            ],
        }
    )
    scene.add_mesh(tm.vertices, tm.faces)
    load = time.perf_counter() - t0
    offset = eye - target
    t = time.perf_counter()
    for k in range(count):
        a = 2 * math.pi * k / count
        c, s = math.cos(a), math.sin(a)
        scene.camera.eye = (target + [c * offset[0] + s * offset[2], offset[1], -s * offset[0] + c * offset[2]]).tolist()
        illume.render(scene)
    return time.perf_counter() - t, load


def thumbnails_pyrender(mesh: str, count: int, size: int, eye, target, fov_deg: float):
    pyrender, _tm, scene, renderer = pyrender_setup(mesh, size, size)
    cam = scene.add(pyrender.PerspectiveCamera(yfov=math.radians(fov_deg)), pose=look_at(eye, target))
    light = scene.add(pyrender.DirectionalLight(color=[0.95, 0.88, 0.78], intensity=math.pi), pose=look_at(eye, target))
    fill = scene.add(pyrender.DirectionalLight(color=[0.28, 0.34, 0.45], intensity=math.pi), pose=look_at(eye, target))
    offset = np.asarray(eye) - np.asarray(target)
    t = time.perf_counter()
    for k in range(count):
        a = 2 * math.pi * k / count
        c, s = math.cos(a), math.sin(a)
        e = np.asarray(target) + [c * offset[0] + s * offset[2], offset[1], -s * offset[0] + c * offset[2]]
        pose = look_at(e, target)
        scene.set_pose(cam, pose)
        scene.set_pose(light, pose)
        scene.set_pose(fill, pose)
        renderer.render(scene)
    renderer.delete()
    return time.perf_counter() - t


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--mesh", required=True)
    ap.add_argument("--width", type=int, default=1920)
    ap.add_argument("--height", type=int, default=1080)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--count", type=int, default=1000)
    ap.add_argument("--size", type=int, default=64)
    ap.add_argument("--rounds", type=int, default=2, help="alternate the tools this many times")
    ap.add_argument("--no-pyrender", action="store_true")
    ap.add_argument("--frames-only", action="store_true", help="only the 1920×1080 frame case")
    args = ap.parse_args()

    import illume

    scene = illume.Scene.load(args.mesh)
    scene.image.width, scene.image.height = args.width, args.height
    eye, target, fov = scene.camera.eye, scene.camera.target, scene.camera.fov
    results = {}
    for round_ in range(args.rounds):
        cli = cli_frame(args.mesh, args.width, args.height, args.repeat)
        results.setdefault("cli_frame", []).append(emit(tool="illume-cli", case="frame", round=round_, seconds=cli)["seconds"])
        py, _ = illume_frame(args.mesh, args.width, args.height, args.repeat)
        results.setdefault("py_frame", []).append(emit(tool="illume-python", case="frame", round=round_, seconds=py)["seconds"])
        if not args.no_pyrender:
            pr, _ = pyrender_frame(args.mesh, args.width, args.height, args.repeat, eye, target, fov)
            results.setdefault("pyrender_frame", []).append(emit(tool="pyrender", case="frame", round=round_, seconds=pr)["seconds"])
        if args.frames_only:
            continue
        b = thumbnails_batch(args.mesh, args.count, args.size)
        results.setdefault("batch_thumbs", []).append(emit(tool="illume-batch", case="thumbnails", round=round_, seconds=b, count=args.count)["seconds"])
        p, load = thumbnails_python(args.mesh, args.count, args.size)
        results.setdefault("py_thumbs", []).append(emit(tool="illume-python", case="thumbnails", round=round_, seconds=p, load=load, count=args.count)["seconds"])
        if not args.no_pyrender:
            q = thumbnails_pyrender(args.mesh, args.count, args.size, eye, target, fov)
            results.setdefault("pyrender_thumbs", []).append(emit(tool="pyrender", case="thumbnails", round=round_, seconds=q, count=args.count)["seconds"])
    med = {k: statistics.median(v) for k, v in results.items()}
    ratios = {"python/cli frame": med["py_frame"] / med["cli_frame"]}
    if "batch_thumbs" in med:
        ratios["python loop/batch thumbnails"] = med["py_thumbs"] / med["batch_thumbs"]
    if "pyrender_frame" in med:
        ratios["python/pyrender frame"] = med["py_frame"] / med["pyrender_frame"]
    if "pyrender_thumbs" in med:
        ratios["python/pyrender thumbnails"] = med["py_thumbs"] / med["pyrender_thumbs"]
    emit(summary={k: round(v, 4) for k, v in med.items()}, ratios={k: round(v, 3) for k, v in ratios.items()})


if __name__ == "__main__":
    main()
