"""illume: a CPU renderer for the classic illumination and shading model.

Ambient, Lambert diffuse and Phong or Blinn–Phong specular light from point,
directional and spot lights, attenuated by distance and depth cueing; flat,
Gouraud and Phong shading; a z-buffer rasterizer and a ray tracer with
shadows and mirrors — the same renderer as the ``illume`` command line, with
the same numbers::

    import illume
    scene = illume.Scene.default()
    scene.materials["gold"].ks = 0.3
    r = illume.render(scene, width=640, samples=4)
    r.image            # (H, W, 3) float32, linear: the PFM's numbers
    r.to_uint8()       # the PNG's codes
    illume.explain(scene, 320, 200)["rgb8"]

See ``help(illume.Scene)``, ``help(illume.render)``, ``illume.plot`` and
``illume.widgets``.
"""

from ._illume import __version__
from ._errors import Error, IllumeWarning, InputError, ResourceError
from ._scene import Materials, Scene, Table, TableList
from ._render import AmbientFit, RenderResult, Terms, explain, fit_ambient, render

__all__ = [
    "AmbientFit",
    "Error",
    "IllumeWarning",
    "InputError",
    "Materials",
    "RenderResult",
    "ResourceError",
    "Scene",
    "Table",
    "TableList",
    "Terms",
    "__version__",
    "choices",
    "explain",
    "fit_ambient",
    "render",
]


def choices() -> dict:
    """Every named value of each setting: backend, shading, specular,
    format, fit and aov (term image) names."""
    from . import _illume

    return _illume.choices()


def __getattr__(name: str):
    # illume.plot and illume.widgets without importing them first (they load
    # matplotlib and ipywidgets only when used).
    if name in ("plot", "widgets"):
        import importlib

        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module 'illume' has no attribute '{name}'")
