"""illume.plot: the charts `illume plot` draws, from the renderer's own functions."""

from __future__ import annotations

import re

import numpy as np
import pytest

import illume
import illume.plot
from conftest import SCENES, run_cli

matplotlib = pytest.importorskip("matplotlib", reason="matplotlib is installed with the test extras")
matplotlib.use("Agg")


def svg_polylines(svg: str):
    """Each polyline of an `illume plot` SVG as its point count."""
    return [len(m.split()) for m in re.findall(r'<polyline[^>]* points="([^"]*)"', svg)]


def test_attenuation_is_f_att_of_each_light(tmp):
    scene = illume.Scene.load(SCENES / "attenuation.toml")
    data = illume.plot.chart(scene, "attenuation")
    series = [s for p in data["panels"] for s in p["series"]]
    assert series, "one curve per attenuating light"
    lights = [s for s in series if s["label"].startswith("light ")]
    assert lights, [s["label"] for s in series]
    for s in lights:
        d, f = np.array(s["points"]).T
        assert np.all(np.diff(d) > 0)
        finite = np.isfinite(f)
        assert np.all((f[finite] >= 0) & (f[finite] <= 1 + 1e-9)), "f_att lies in [0, 1]"
    # The same chart as the command line draws: as many curves, as many points.
    run_cli("plot", "attenuation", SCENES / "attenuation.toml", "-o", tmp / "a.svg")
    assert sorted(len(s["points"]) for s in series) == sorted(n for n in svg_polylines((tmp / "a.svg").read_text()) if n in {len(s["points"]) for s in series})
    fig = illume.plot.attenuation(scene)
    assert len(fig.axes) == len(data["panels"])
    assert sum(len(ax.lines) for ax in fig.axes) >= len(series)


def test_an_inverse_square_curve_is_one_over_d_squared():
    scene = illume.Scene.from_dict(
        {
            "lights": [{"position": [0, 2, 0], "attenuation": "inverse-square"}],
            "objects": [{"sphere": {"center": [0, 0, 0], "radius": 1}}],
        }
    )
    data = illume.plot.chart(scene, "attenuation")
    s = next(s for p in data["panels"] for s in p["series"] if s["points"])
    d, f = np.array(s["points"]).T
    far = d > 1.0
    assert np.allclose(f[far], np.minimum(1.0, 1.0 / d[far] ** 2), rtol=1e-5)


def test_depth_cue_and_scanline():
    scene = illume.Scene.load(SCENES / "depth_cue.toml")
    fig = illume.plot.depth_cue(scene)
    assert fig.axes
    s = illume.plot.chart(scene, "scanline", row=10, width=64, height=48)
    reds = next(x for p in s["panels"] for x in p["series"] if x["label"] == "R")
    image = illume.render(scene, width=64, height=48).image
    xs, values = np.array(reds["points"]).T
    # The curve is the image's row: its red channel at each pixel centre, as float32.
    assert np.array_equal(xs, np.arange(64) + 0.5)
    assert np.array_equal(values.astype(np.float32), image[10, :, 0])
    with pytest.raises(illume.InputError, match="row"):
        illume.plot.chart(scene, "scanline", row=1000)
    with pytest.raises(illume.InputError, match="depth"):
        illume.plot.depth_cue(illume.Scene.load(SCENES / "spheres.toml"))
