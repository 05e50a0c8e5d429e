"""The package as an editor and help() see it: docstrings everywhere, the stubs
beside the extension, the normative names of SPEC §4b."""

from __future__ import annotations

import inspect
from pathlib import Path

import illume
import illume._illume as ext
import illume.plot
import illume.widgets


def public(obj):
    for name, member in inspect.getmembers(obj):
        if not name.startswith("_") or name in ("__init__",):
            yield name, member


def test_everything_public_has_a_docstring():
    missing = []
    for name in illume.__all__:
        obj = getattr(illume, name)
        if not isinstance(obj, str) and not (obj.__doc__ or "").strip():
            missing.append(name)
    for cls in (illume.Scene, illume.RenderResult, illume.AmbientFit, illume.Table, illume.Materials, illume.TableList, ext.Document, ext.RenderResult):
        for name, member in public(cls):
            if callable(member) or isinstance(member, property):
                if name in ("__init__",) or name in dir(object) or name in dir(dict) or name in ("count", "index"):
                    continue
                if not (getattr(member, "__doc__", None) or "").strip():
                    missing.append(f"{cls.__name__}.{name}")
    for module in (illume.plot, illume.widgets):
        for name, member in public(module):
            if inspect.isfunction(member) and member.__module__ == module.__name__ and not (member.__doc__ or "").strip():
                missing.append(f"{module.__name__}.{name}")
    assert not missing, missing


def test_the_stubs_and_py_typed_are_installed():
    here = Path(illume.__file__).parent
    assert (here / "py.typed").exists()
    stub = (here / "_illume.pyi").read_text()
    for name in ("class Document", "class RenderResult", "def fit_ambient_samples", "def choices"):
        assert name in stub


def test_the_normative_names_exist():
    for name in ("Scene", "render", "explain", "fit_ambient", "Error"):
        assert hasattr(illume, name)
    for name in ("load", "from_toml", "from_dict", "default", "to_toml", "add_mesh", "materials", "lights", "ambient", "depth_cue", "camera", "render", "image"):
        assert hasattr(illume.Scene, name), name
    r = illume.render(illume.Scene.default(), width=8, height=6, aovs=["diffuse"])
    for name in ("image", "to_uint8", "terms", "stats", "save", "_repr_png_"):
        assert hasattr(r, name), name
    e = illume.InputError("m", file="f", line=3, fix="x")
    assert (e.file, e.line, e.fix) == ("f", 3, "x") and isinstance(e, illume.Error)
    assert issubclass(illume.ResourceError, illume.Error)


def test_a_tqdm_bar_shows_progress(monkeypatch):
    import pytest

    tqdm_auto = pytest.importorskip("tqdm.auto")
    bars = []

    class Recording(tqdm_auto.tqdm):
        def close(self):
            bars.append((self.n, self.total, self.desc))
            super().close()

    monkeypatch.setattr(tqdm_auto, "tqdm", Recording)
    illume.render(illume.Scene.default(), width=320, height=180, progress=True)
    assert bars and bars[-1][0] == bars[-1][1] > 0 and bars[-1][2] == "render"
