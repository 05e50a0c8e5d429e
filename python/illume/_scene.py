"""``illume.Scene``: a scene as its TOML document, edited through attributes.

Every assignment is checked by the scene file's own builder before it is kept,
so a value is refused with the message the scene file would get for it, and a
refused assignment leaves the scene as it was.
"""

from __future__ import annotations

import json
import os
import warnings as _warnings
from typing import Any, Dict, Iterator, List, Mapping, Optional, Sequence, Union

import numpy as np

from . import _illume
from ._errors import IllumeWarning, InputError

PathLike = Union[str, "os.PathLike[str]"]

# The scene file's defaults (docs/scene-format.md) for the keys a document may
# leave out. [image], [render] and [camera] are read from the built scene
# instead (they are exact there), so only the others are listed.
_DEFAULTS: Dict[str, Dict[str, Any]] = {
    "ambient": {"intensity": 0.2, "field": None},
    "depth_cue": {
        "color": [0.0, 0.0, 0.0],
        "front": None,
        "back": None,
        "front_scale": 1.0,
        "back_scale": 0.0,
        "curve": "linear",
        "steepness": 10.0,
    },
    "lights": {
        "kind": "point",
        "position": None,
        "direction": None,
        "intensity": 1.0,
        "attenuation": "none",
        "cutoff": None,
        "exponent": 0.0,
        "outer_cone": None,
        "inner_cone": 0.0,
    },
    "materials": {
        "color": [1.0, 1.0, 1.0],
        "ka": 0.2,
        "kd": 0.8,
        "ks": 0.0,
        "specular_color": [1.0, 1.0, 1.0],
        "shininess": 32.0,
        "specular": None,
        "mirror": 0.0,
        "emission": 0.0,
        "unlit": False,
        "texture": None,
        "ambient_texture": None,
        "specular_texture": None,
        "texture_wrap": "repeat",
    },
    "objects": {
        "name": None,
        "sphere": None,
        "plane": None,
        "mesh": None,
        "material": None,
        "transform": None,
        "crease_angle": 60.0,
    },
}
_KEYS: Dict[str, Sequence[str]] = {
    "image": ("width", "height", "background", "samples", "encoding"),
    "camera": ("eye", "target", "up", "fov", "near", "far", "projection", "view_height", "gltf", "gltf_camera"),
    "render": ("backend", "shading", "cull_backfaces", "specular", "shadows", "max_depth", "terms"),
    **{table: tuple(keys) for table, keys in _DEFAULTS.items()},
}


def _plain(value: Any) -> Any:
    """Tuples and numpy arrays as lists, numpy scalars as Python numbers."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    return value


class Table:
    """One table of the scene (``scene.image``, ``scene.materials["gold"]``,
    ``scene.lights[0]``): its keys as attributes, read with the scene file's
    defaults and assigned with its checks. Assigning None removes a key (it
    takes its default again)."""

    __slots__ = ("_doc", "_path", "_table")

    def __init__(self, doc: Any, path: List[Union[str, int]], table: str) -> None:
        object.__setattr__(self, "_doc", doc)
        object.__setattr__(self, "_path", path)
        object.__setattr__(self, "_table", table)

    def _check(self, key: str) -> None:
        known = _KEYS[self._table]
        if key not in known:
            raise AttributeError(
                f"{self._where()} has no key '{key}'; its keys are: {', '.join(known)}"
            )

    def _where(self) -> str:
        text = ""
        for k in self._path:
            text += f"[{k}]" if isinstance(k, int) else (("." if text else "") + k)
        return text

    def __getattr__(self, key: str) -> Any:
        if key.startswith("_"):
            raise AttributeError(key)
        self._check(key)
        value = self._doc.get(self._path + [key])
        if value is not None:
            return value
        if self._table in ("image", "render", "camera"):
            return self._doc.effective(self._table, key)
        return _DEFAULTS[self._table][key]

    def __setattr__(self, key: str, value: Any) -> None:
        self._check(key)
        self._doc.set(self._path + [key], _plain(value))

    def __delattr__(self, key: str) -> None:
        self._check(key)
        self._doc.set(self._path + [key], None)

    def __getitem__(self, key: str) -> Any:
        return self.__getattr__(key)

    def __setitem__(self, key: str, value: Any) -> None:
        self.__setattr__(key, value)

    def __dir__(self) -> List[str]:
        return list(_KEYS[self._table])

    def to_dict(self) -> Dict[str, Any]:
        """The keys the document sets (not the defaults)."""
        return dict(self._doc.get(self._path) or {})

    def __repr__(self) -> str:
        shown = ", ".join(f"{k}={v!r}" for k, v in self.to_dict().items())
        return f"<{self._where()}: {shown or 'all defaults'}>"


class Materials(Mapping[str, Table]):
    """``scene.materials``: the ``[materials.NAME]`` tables by name.
    ``scene.materials["gold"] = {"color": [1, 0.8, 0.3], "ks": 0.6}`` adds or
    replaces one; ``del scene.materials["gold"]`` removes it."""

    def __init__(self, doc: Any) -> None:
        self._doc = doc

    def __getitem__(self, name: str) -> Table:
        if name not in self._doc.keys(["materials"]):
            known = ", ".join(self._doc.keys(["materials"])) or "none"
            raise KeyError(f"material '{name}' is not defined (the scene has: {known})")
        return Table(self._doc, ["materials", name], "materials")

    def __setitem__(self, name: str, value: Mapping[str, Any]) -> None:
        self._doc.set(["materials", name], _plain(dict(value)))

    def __delitem__(self, name: str) -> None:
        self[name]
        self._doc.set(["materials", name], None)

    def __iter__(self) -> Iterator[str]:
        return iter(self._doc.keys(["materials"]))

    def __len__(self) -> int:
        return len(self._doc.keys(["materials"]))

    def __repr__(self) -> str:
        return f"<materials: {', '.join(self) or 'none'}>"


class TableList(Sequence[Table]):
    """``scene.lights`` (or ``scene.objects``): the ``[[lights]]`` tables in
    order. ``append(dict)`` adds one, ``del scene.lights[i]`` removes one,
    ``scene.lights[0] = {...}`` replaces one."""

    def __init__(self, doc: Any, table: str) -> None:
        self._doc = doc
        self._table = table

    def __len__(self) -> int:
        return self._doc.len([self._table])

    def _index(self, i: int) -> int:
        n = len(self)
        j = i + n if i < 0 else i
        if not 0 <= j < n:
            raise IndexError(f"{self._table}[{i}] does not exist: the scene has {n}")
        return j

    def __getitem__(self, i):  # type: ignore[override]
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(len(self)))]
        return Table(self._doc, [self._table, self._index(i)], self._table)

    def __setitem__(self, i: int, value: Mapping[str, Any]) -> None:
        self._doc.set([self._table, self._index(i)], _plain(dict(value)))

    def __delitem__(self, i: int) -> None:
        self._doc.set([self._table, self._index(i)], None)

    def append(self, value: Mapping[str, Any]) -> None:
        """Adds a table at the end, checked as the scene file checks it."""
        self._doc.set([self._table, len(self)], _plain(dict(value)))

    def __repr__(self) -> str:
        return f"<{self._table}: {len(self)}>"


class Scene:
    """A scene: camera, image and render settings, lights, materials and
    objects, as the scene file describes them (docs/scene-format.md).

    Make one with :meth:`load`, :meth:`from_toml`, :meth:`from_dict` or
    :meth:`default`; change it through its attributes (``scene.image.width =
    320``, ``scene.materials["gold"].ks = 0.3``, ``scene.lights[0].position =
    (1, 2, 3)``), each checked as the scene file checks it; add meshes from
    numpy with :meth:`add_mesh` or from trimesh with :meth:`add_trimesh`.
    A Scene pickles with its meshes.
    """

    def __init__(self, _document: Any) -> None:
        if not isinstance(_document, _illume.Document):
            raise TypeError(
                "make a Scene with illume.Scene.load(path), .from_toml(text), "
                ".from_dict(d) or .default()"
            )
        self._doc = _document
        self._warn()

    def _warn(self) -> None:
        for text, _kind in self._doc.warnings():
            _warnings.warn(text, IllumeWarning, stacklevel=3)

    # --- making one -------------------------------------------------------

    @classmethod
    def load(cls, path: PathLike) -> "Scene":
        """Reads a scene file (``.toml``), or a mesh or glTF file on its own
        (``.obj``, ``.ply``, ``.gltf``, ``.glb``: framed and lit as ``illume
        render FILE`` does; its image and render settings can be changed).
        Raises :class:`illume.InputError` naming the file, line and fix."""
        return cls(_illume.Document.load(os.fspath(path)))

    @classmethod
    def from_toml(cls, text: str, base: Optional[PathLike] = None, name: str = "<toml>") -> "Scene":
        """A scene from the text of a scene file. Mesh, texture and samples
        paths are relative to ``base`` (default: the current folder)."""
        # Absolute, so that a later os.chdir does not move the files it names.
        base = os.getcwd() if base is None else os.path.abspath(os.fspath(base))
        return cls(_illume.Document.from_toml(text, name, base))

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], base: Optional[PathLike] = None) -> "Scene":
        """A scene from a dict of the scene file's shape: ``{"camera": {...},
        "lights": [{...}], "materials": {"gold": {...}}, "objects": [...]}``."""
        scene = cls.from_toml("", base=base, name="<dict>")
        scene._doc.replace(_plain(dict(d)))
        scene._warn()
        return scene

    @classmethod
    def default(cls) -> "Scene":
        """The embedded default scene (what ``illume render`` draws)."""
        return cls(_illume.Document.default())

    def copy(self) -> "Scene":
        """An independent copy (meshes shared until changed)."""
        import pickle

        return pickle.loads(pickle.dumps(self))

    # --- reading it back --------------------------------------------------

    def to_toml(self) -> str:
        """The scene as a scene file's text. In-memory meshes appear as
        ``mesh = "memory:N"``, which only this Scene (or its pickle) can draw."""
        return self._doc.to_toml()

    def to_dict(self) -> Dict[str, Any]:
        """The document as a dict (what :meth:`from_dict` takes)."""
        return {k: self._doc.get([k]) for k in _KEYS if self._doc.get([k]) is not None}

    @property
    def warnings(self) -> List[str]:
        """What the loaders repaired in files other tools made (also given
        to Python's ``warnings`` module as :class:`illume.IllumeWarning`)."""
        return [text for text, _kind in self._doc.warnings()]

    @property
    def triangle_count(self) -> int:
        """Triangles in all meshes."""
        return self._doc.counts()[0]

    # --- the tables -------------------------------------------------------

    @property
    def image(self) -> Table:
        """``[image]``: width, height, background, samples, encoding."""
        return Table(self._doc, ["image"], "image")

    @property
    def camera(self) -> Table:
        """``[camera]``: eye, target, up, fov, near, far, projection, view_height."""
        return Table(self._doc, ["camera"], "camera")

    @property
    def render(self) -> Table:
        """``[render]``: backend, shading, cull_backfaces, specular, shadows, max_depth, terms."""
        return Table(self._doc, ["render"], "render")

    @property
    def ambient(self) -> Table:
        """``[ambient]``: intensity (scalar or RGB) or field. Assign a number,
        an RGB triple, a dict of the table, or :attr:`AmbientFit.ambient`."""
        return Table(self._doc, ["ambient"], "ambient")

    @ambient.setter
    def ambient(self, value: Any) -> None:
        if isinstance(value, Mapping):
            table = _plain(dict(value))
        else:
            table = {"intensity": _plain(value)}
        self._doc.set(["ambient"], table)

    @property
    def depth_cue(self) -> Optional[Table]:
        """``[depth_cue]``, or None when the scene has none. Assign a dict
        (``{"front": 2, "back": 10, "color": [0.5, 0.5, 0.6]}``) or None."""
        if self._doc.get(["depth_cue"]) is None:
            return None
        return Table(self._doc, ["depth_cue"], "depth_cue")

    @depth_cue.setter
    def depth_cue(self, value: Optional[Mapping[str, Any]]) -> None:
        self._doc.set(["depth_cue"], None if value is None else _plain(dict(value)))

    @property
    def lights(self) -> TableList:
        """``[[lights]]``: point, directional and spot lights, in order."""
        return TableList(self._doc, "lights")

    @property
    def materials(self) -> Materials:
        """``[materials.NAME]``, by name."""
        return Materials(self._doc)

    @property
    def objects(self) -> TableList:
        """``[[objects]]``: spheres, planes and meshes, in order."""
        return TableList(self._doc, "objects")

    # --- adding geometry --------------------------------------------------

    def add_mesh(
        self,
        vertices: Any,
        faces: Any,
        normals: Any = None,
        uvs: Any = None,
        colors: Any = None,
        material: Optional[str] = None,
        *,
        name: Optional[str] = None,
        transform: Optional[Mapping[str, Any]] = None,
        crease_angle: Optional[float] = None,
    ) -> int:
        """Adds a mesh from arrays: ``vertices`` (N, 3) floats, ``faces``
        (M, 3) vertex indices (or (M, k) polygons), and per vertex optional
        ``normals`` (N, 3), ``uvs`` (N, 2, OpenGL's convention: v up, as
        OBJ, PLY and trimesh store them) and linear ``colors`` (N, 3) ≥ 0.
        Drawn exactly as a PLY file of the same arrays. ``material`` names
        a ``[materials.NAME]``; ``transform`` and ``crease_angle`` are the
        object keys of the scene file. Returns the object's index."""
        v = np.ascontiguousarray(vertices, dtype=np.float64)
        f = np.asarray(faces)
        if v.ndim != 2 or v.shape[1] != 3:
            raise InputError(f"vertices must be an (N, 3) array, not {v.shape}", fix="give one row x, y, z per vertex")
        if f.ndim != 2 or f.shape[1] < 3:
            raise InputError(f"faces must be an (M, 3) array of vertex indices, not {f.shape}", fix="give one row of 3 indices per triangle")
        if f.size and (not np.issubdtype(f.dtype, np.integer) and not np.all(np.mod(f, 1) == 0)):
            raise InputError("faces must hold whole vertex indices", fix="give an integer array")
        if f.size and f.min() < 0:
            raise InputError(f"faces has a negative vertex index ({f.min()})", fix="use indices from 0")
        f = np.ascontiguousarray(f, dtype=np.uint32)

        def per_vertex(a: Any, columns: int) -> Optional[np.ndarray]:
            if a is None:
                return None
            return np.ascontiguousarray(a, dtype=np.float32).reshape(-1, columns)

        obj: Dict[str, Any] = {}
        for key, value in (("name", name), ("material", material), ("transform", transform), ("crease_angle", crease_angle)):
            if value is not None:
                obj[key] = _plain(value)
        index = self._doc.add_mesh(v, f, per_vertex(normals, 3), per_vertex(uvs, 2), per_vertex(colors, 3), obj)
        return index

    def add_trimesh(self, mesh: Any, material: Optional[str] = None, *, vertex_normals: bool = False, **keys: Any) -> int:
        """Adds a ``trimesh.Trimesh`` (or every geometry of a
        ``trimesh.Scene``, placed by its graph): its vertices and faces, and
        its texture coordinates and vertex colours where it has them. Normals
        are computed by illume with the crease angle unless
        ``vertex_normals=True`` takes trimesh's. Returns the last object's index."""
        if hasattr(mesh, "dump") and not hasattr(mesh, "faces"):
            index = -1
            for geometry in mesh.dump(concatenate=False):
                index = self.add_trimesh(geometry, material, vertex_normals=vertex_normals, **keys)
            return index
        uvs = colors = None
        visual = getattr(mesh, "visual", None)
        if visual is not None:
            kind = getattr(visual, "kind", None)
            if kind == "texture" and getattr(visual, "uv", None) is not None:
                uvs = np.asarray(visual.uv, dtype=np.float32)
            elif kind == "vertex":
                rgba = np.asarray(visual.vertex_colors, dtype=np.float32)[:, :3] / 255.0
                # trimesh's colours are sRGB bytes; illume's vertex colours are linear.
                colors = np.where(rgba <= 0.04045, rgba / 12.92, ((rgba + 0.055) / 1.055) ** 2.4)
        normals = np.asarray(mesh.vertex_normals, dtype=np.float32) if vertex_normals else None
        return self.add_mesh(mesh.vertices, mesh.faces, normals=normals, uvs=uvs, colors=colors, material=material, **keys)

    def add_sphere(self, center: Sequence[float], radius: float, material: Optional[str] = None, **keys: Any) -> int:
        """Adds a sphere object. Returns its index."""
        obj = {"sphere": {"center": _plain(center), "radius": float(radius)}, **_plain(keys)}
        if material is not None:
            obj["material"] = material
        self.objects.append(obj)
        return len(self.objects) - 1

    def add_plane(self, point: Sequence[float], normal: Sequence[float], material: Optional[str] = None, **keys: Any) -> int:
        """Adds an infinite one-sided plane. Returns its index."""
        obj = {"plane": {"point": _plain(point), "normal": _plain(normal)}, **_plain(keys)}
        if material is not None:
            obj["material"] = material
        self.objects.append(obj)
        return len(self.objects) - 1

    # --- pickling ---------------------------------------------------------

    def __reduce__(self):
        doc = self._doc
        if doc.is_mesh_file():
            return (_restore_mesh_file, (os.fspath(doc.name()), doc.settings_toml()))
        dir_ = doc.dir()
        return (_restore, (doc.to_toml(), os.fspath(doc.name()), None if dir_ is None else os.fspath(dir_), doc.mesh_arrays()))

    def __repr__(self) -> str:
        triangles, objects, lights = self._doc.counts()
        i = self.image
        return (
            f"<illume.Scene {self._doc.name()}: {i.width}×{i.height}, {objects} objects "
            f"({triangles} triangles), {lights} lights, {self.render.backend}/{self.render.shading}>"
        )


def _restore(text: str, name: str, dir_: Optional[str], meshes: list) -> Scene:
    scene = Scene.__new__(Scene)
    scene._doc = _illume.Document.restore(text, name, dir_, meshes)
    return scene


def _restore_mesh_file(path: str, settings: str) -> Scene:
    scene = Scene.__new__(Scene)
    scene._doc = _illume.Document.restore_mesh_file(path, settings)
    return scene


def overrides_json(options: Mapping[str, Any]) -> str:
    """``render``'s keyword arguments as a batch manifest's overrides (JSON)."""
    o: Dict[str, Any] = {}
    terms: Dict[str, bool] = {}
    aovs: List[str] = []
    for key, value in options.items():
        if value is None:
            continue
        if key == "srgb":
            if value:
                o["encoding"] = "srgb"
        elif key == "cull":
            o["cull_backfaces"] = bool(value)
        elif key.startswith("no_") and key[3:] in ("ambient", "diffuse", "specular", "attenuation", "depth_cue", "mirror", "emission"):
            if value:
                terms[key[3:]] = False
        elif key == "terms":
            terms.update({str(k): bool(v) for k, v in dict(value).items()})
        elif key in ("aovs", "aov"):
            names = [value] if isinstance(value, str) else list(value)
            for n in names:
                if n == "all":
                    aovs.extend(_illume.choices()["aov"])
                else:
                    aovs.append(n)
        else:
            o[key] = _plain(value)
    if terms:
        o["terms"] = terms
    if aovs:
        o["aovs"] = aovs
    return json.dumps(o)
