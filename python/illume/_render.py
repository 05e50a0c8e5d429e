"""``illume.render``, ``illume.explain`` and ``illume.fit_ambient``."""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, Iterator, List, Mapping, Optional, Sequence, Union

import numpy as np

from . import _illume
from ._errors import InputError
from ._scene import Scene, overrides_json

Progress = Union[bool, Callable[[int, int], Any], None]


class Terms(Mapping[str, np.ndarray]):
    """The term images of a render, by name (``"diffuse"``, ``"depth"``, …):
    linear float32, before depth cueing; (H, W, 3), or (H, W) for
    ``depth``, ``depth-cue`` and ``object-id``. Each is made on first use."""

    def __init__(self, result: Any) -> None:
        self._result = result
        self._made: Dict[str, np.ndarray] = {}

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self._made:
            if name not in self._result.term_names():
                names = ", ".join(self._result.term_names()) or "none"
                raise KeyError(f"no term image '{name}' (this render has: {names}; render with aovs=[\"{name}\"])")
            self._made[name] = self._result.term(name)
        return self._made[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._result.term_names())

    def __len__(self) -> int:
        return len(self._result.term_names())


class RenderResult:
    """What :func:`render` returns: the image as numpy, its 8-bit codes,
    the term images, the counters, and :meth:`save`."""

    def __init__(self, result: Any) -> None:
        self._result = result
        self._image: Optional[np.ndarray] = None
        self.terms = Terms(result)

    @property
    def image(self) -> np.ndarray:
        """(H, W, 3) float32, linear and unclamped: the numbers of the PFM
        that ``illume render -o out.pfm`` writes, bit for bit."""
        if self._image is None:
            self._image = self._result.image()
        return self._image

    @property
    def shape(self) -> tuple:
        """(H, W, 3)."""
        return tuple(self.image.shape)

    @property
    def stats(self) -> Dict[str, Any]:
        """backend, shading, seconds (the render's wall time), width,
        height, samples, triangles, objects, lights, and ``text``: the
        backend's counters as ``--stats`` prints them."""
        return self._result.stats()

    def to_uint8(self, encoding: Optional[str] = None) -> np.ndarray:
        """(H, W, 3) uint8: the PNG's codes, in the scene's encoding or
        ``"linear"`` (0.5 → 128) or ``"srgb"``."""
        return self._result.to_uint8(encoding)

    def png(self, encoding: Optional[str] = None) -> bytes:
        """The PNG file's bytes."""
        return self._result.png(encoding)

    def save(self, path: Union[str, "os.PathLike[str]"], format: Optional[str] = None) -> None:
        """Writes the image as ``illume render -o PATH`` does: PNG, PFM or
        OpenEXR by the extension (or ``format``), with the term images
        beside it (``OUT.TERM.EXT``) or as EXR layers. A failed write leaves
        no partial file."""
        self._result.save(os.fspath(path), format)

    def _repr_png_(self) -> bytes:
        return self.png()

    def __repr__(self) -> str:
        s = self.stats
        return f"<illume.RenderResult {s['width']}×{s['height']} {s['backend']}/{s['shading']} in {s['seconds']:.3f} s>"


def _progress_callback(progress: Progress, description: str) -> Optional[Callable[[int, int], Any]]:
    if progress is None or progress is False:
        return None
    if callable(progress):
        return progress
    try:
        from tqdm.auto import tqdm
    except ImportError:
        tqdm = None
    state: Dict[str, Any] = {}

    def report(done: int, total: int) -> None:
        if tqdm is not None:
            bar = state.get("bar")
            if bar is None:
                bar = state["bar"] = tqdm(total=total, desc=description, unit="work", leave=False)
            bar.update(done - bar.n)
            if done >= total:
                bar.close()
        else:
            sys.stderr.write(f"\r{description}: {100 * done // max(total, 1)}%")
            if done >= total:
                sys.stderr.write("\n")

    return report


def render(scene: Scene, *, progress: Progress = False, **overrides: Any) -> RenderResult:
    """Renders the scene. The keyword arguments are the command line's
    settings (a batch manifest's keys): ``width``, ``height``, ``samples``,
    ``encoding`` (or ``srgb=True``), ``backend``, ``shading``, ``specular``,
    ``cull_backfaces``, ``shadows``, ``max_depth``, ``terms={"specular":
    False}`` (or ``no_specular=True``), and ``aovs=["diffuse", "depth"]``
    (or ``"all"``) for term images.

    The GIL is released while it renders (other Python threads run), and
    Ctrl-C stops it with KeyboardInterrupt. ``progress=True`` shows a tqdm
    bar (a percentage on stderr without tqdm); a callable gets ``(done, total)``.
    """
    callback = _progress_callback(progress, "render")
    return RenderResult(scene._doc.render(overrides_json(overrides), callback))


def explain(scene: Scene, x: int, y: int, **overrides: Any) -> Dict[str, Any]:
    """Every quantity of the model behind pixel (x, y), as the dict of
    ``illume explain --json`` (SPEC §4): each sample's hit, each light's
    L, d, f_att, N·L and terms, I_a(P), the depth cue, the value before and
    after clamping, and ``rgb8``, exactly the rendered PNG's pixel."""
    import json

    return json.loads(scene._doc.explain(int(x), int(y), overrides_json(overrides)))


_ORDER = {
    "linear": ["c0", "cx", "cy", "cz"],
    "quadratic": ["c0", "cx", "cy", "cz", "cxx", "cyy", "czz", "cxy", "cyz", "czx"],
}


@dataclass
class AmbientFit:
    """A fitted ambient field I_a(x, y, z), per channel a polynomial with
    coefficients in :attr:`terms` order, and how well it fits the samples."""

    fit: str
    coefficients: Dict[str, List[float]]
    rms: List[float]
    max_abs: List[float]
    count: int
    residuals: np.ndarray = field(repr=False)

    @property
    def terms(self) -> List[str]:
        """The coefficients' order: c0, cx, cy, cz (and cxx, cyy, czz, cxy, cyz, czx)."""
        return list(_ORDER[self.fit])

    @property
    def ambient(self) -> Dict[str, Any]:
        """The value to assign: ``scene.ambient = fit.ambient``."""
        return {"field": {k: list(v) for k, v in self.coefficients.items()}}

    def evaluate(self, points: Any) -> np.ndarray:
        """I_a at (N, 3) points, (N, 3) RGB, before the renderer clamps negatives to 0."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        x, y, z = p[:, 0], p[:, 1], p[:, 2]
        basis = [np.ones_like(x), x, y, z]
        if self.fit == "quadratic":
            basis += [x * x, y * y, z * z, x * y, y * z, z * x]
        b = np.stack(basis, axis=1)
        return np.stack([b @ np.asarray(self.coefficients[c]) for c in "rgb"], axis=1)

    def to_toml(self) -> str:
        """``[ambient]`` with the field, as ``illume fit-ambient`` prints it."""
        lists = {c: "[" + ", ".join(repr(float(v)) for v in self.coefficients[c]) + "]" for c in "rgb"}
        return f"[ambient]\nfield = {{ r = {lists['r']}, g = {lists['g']}, b = {lists['b']} }}\n"


def fit_ambient(samples: Union[str, "os.PathLike[str]", Any], fit: str = "linear") -> AmbientFit:
    """Fits I_a(x, y, z) by least squares to measured samples: an (N, 6)
    array of x, y, z, r, g, b, or a CSV file with that header (as ``illume
    fit-ambient`` reads it). ``fit`` is ``"linear"`` (4 coefficients per
    channel) or ``"quadratic"`` (10). The residuals are f(p) − I per sample."""
    if isinstance(samples, (str, os.PathLike)):
        coefficients, rms, max_abs, count = _illume.fit_ambient_csv(os.fspath(samples), fit)
        rows = None
    else:
        rows = np.asarray(samples, dtype=np.float64)
        if rows.ndim != 2 or rows.shape[1] != 6:
            raise InputError(f"samples must be an (N, 6) array of x, y, z, r, g, b, not {rows.shape}", fix="one row per measurement")
        coefficients, rms, max_abs, count = _illume.fit_ambient_samples(rows.tolist(), fit)
    result = AmbientFit(fit, dict(zip("rgb", coefficients)), rms, max_abs, count, np.empty((0, 3)))
    if rows is None:
        rows = _read_csv(os.fspath(samples))
    if rows is not None:
        result.residuals = result.evaluate(rows[:, :3]) - rows[:, 3:6]
    return result


def _read_csv(path: str) -> Optional[np.ndarray]:
    """The samples of a CSV file for the residuals (None if numpy cannot read
    it plainly; the fit itself used illume's reader)."""
    try:
        with open(path, encoding="utf-8") as f:
            lines = [l for l in f if l.strip() and not l.lstrip().startswith("#")]
        header = lines[0].strip().lower().replace(" ", "").split(",")
        data = np.loadtxt(lines[1:], delimiter=",", ndmin=2, comments="#")
        columns = [header.index(c) for c in ("x", "y", "z", "r", "g", "b")]
        return data[:, columns]
    except (OSError, ValueError, IndexError):
        return None
