"""``illume.widgets.explore(scene)``: the model's parameters as ipywidgets
sliders beside the image, re-rendered as they move (a reduced preview while a
slider is dragged, the full image when it is let go), and a clicked pixel's
explanation below — ``illume serve``'s page inside a notebook.

Needs ``ipywidgets`` (and ``ipyevents`` for clicks): ``pip install
ipywidgets ipyevents``.
"""

from __future__ import annotations

import html
import threading
from typing import Any, Callable, Dict, List, Optional, Tuple

from ._errors import Error
from ._render import explain, render
from ._scene import Scene

# How much smaller the preview is, per side, while a slider moves.
PREVIEW_SCALE = 4


def _terms_controls(scene: Scene) -> List[Tuple[List[Any], str, Any]]:
    controls: List[Tuple[List[Any], str, Any]] = []
    terms = scene.render.terms
    for key, label in (
        ("ambient", "ambient I_a·k_a"),
        ("diffuse", "diffuse k_d·(N·L)"),
        ("specular", "specular k_s·(R·V)^n"),
        ("attenuation", "attenuation f_att(d)"),
        ("depth_cue", "depth cueing s_o"),
        ("mirror", "mirror k_r"),
    ):
        controls.append((["render", "terms", key], label, ("bool", bool(terms.get(key, True)))))
    return controls


def _number(path: List[Any], label: str, value: Any, hi: float, step: float, cap: Optional[float] = None) -> Tuple[List[Any], str, Any]:
    """A slider for a scalar, or for an RGB triple a multiplier of it (so
    that its hue stays as the scene gives it). The slider's value lies on
    its step grid, so the page never snaps it to a different one."""
    if isinstance(value, (list, tuple)):
        base = [float(c) for c in value]
        top = max(base) if base else 0.0
        most = 2.0 if cap is None or top <= 0 else min(2.0, cap / top)
        scale = lambda f, base=base: [c * f for c in base]  # noqa: E731
        return (path, label + " ×", ("float", 1.0, 0.0, most, 0.01, scale))
    v = float(value)
    while abs(round(v / step) * step - v) > 1e-9 * max(1.0, abs(v)) and step > 1e-6:
        step /= 10
    return (path, label, ("float", v, 0.0, max(hi, v), step, None))


def _controls(scene: Scene) -> List[Tuple[List[Any], str, Any]]:
    """(key path, label, (kind, value, ...)) for every control."""
    from ._illume import choices

    names = choices()
    c: List[Tuple[List[Any], str, Any]] = [
        (["render", "backend"], "backend", ("choice", scene.render.backend, names["backend"])),
        (["render", "shading"], "shading", ("choice", scene.render.shading, names["shading"])),
        (["render", "specular"], "specular model", ("choice", scene.render.specular, names["specular"])),
        (["render", "shadows"], "shadows (trace)", ("bool", bool(scene.render.shadows))),
    ]
    c += _terms_controls(scene)
    if not scene._doc.is_mesh_file():
        if scene._doc.get(["ambient", "field"]) is None:
            c.append(_number(["ambient", "intensity"], "I_a ambient light", scene.ambient.intensity, 1.0, 0.01))
        for name in scene.materials:
            m = scene.materials[name]
            for key, label, hi, step, cap in (
                ("ka", "k_a", 1.0, 0.01, 1.0),
                ("kd", "k_d", 1.0, 0.01, 1.0),
                ("ks", "k_s", 1.0, 0.01, 1.0),
                ("shininess", "n", 256.0, 1.0, None),
                ("mirror", "k_r", 1.0, 0.01, 1.0),
            ):
                c.append(_number(["materials", name, key], f"{name}: {label}", getattr(m, key), hi, step, cap))
        for i, light in enumerate(scene.lights):
            c.append(_number(["lights", i, "intensity"], f"light {i}: I_p", light.intensity, 2.0, 0.01))
        if scene.depth_cue is not None:
            cue = scene.depth_cue
            front, back = float(cue.front), float(cue.back)
            span = max(back - front, 1.0)
            c.append(_number(["depth_cue", "front"], "z_f depth-cue front", front, back + span, 0.05))
            c.append(_number(["depth_cue", "back"], "z_b depth-cue back", back, back + 2 * span, 0.05))
    return c


class Explorer:
    """The widget :func:`explore` returns (its ``.widget`` is what a notebook
    shows): sliders, the image, the clicked pixel's explanation."""

    def __init__(self, scene: Scene, width: Optional[int] = None, height: Optional[int] = None) -> None:
        import ipywidgets as w

        self.scene = scene.copy()
        if width is not None:
            self.scene.image.width = width
        if height is not None:
            self.scene.image.height = height
        self._lock = threading.Lock()
        self.renders = 0
        self.image = w.Image(format="png", layout=w.Layout(width=f"{self.scene.image.width}px", height=f"{self.scene.image.height}px"))
        self.image.add_class("illume-image")
        self.status = w.HTML()
        self.status.add_class("illume-status")
        self.explanation = w.HTML("<i>click a pixel to explain it</i>")
        self.explanation.add_class("illume-explain")
        self.sliders: Dict[str, Any] = {}
        rows = []
        for path, label, spec in _controls(self.scene):
            control = self._make(w, label, spec)
            key = ".".join(str(p) for p in path)
            control.add_class("illume-control")
            control.add_class("illume-" + key.replace(".", "-").replace("_", "-"))
            self.sliders[key] = control
            control.observe(self._changed(path, spec[0], spec[5] if spec[0] == "float" else None), names="value")
            if spec[0] == "float":
                # While dragging (continuous updates), a preview; on release, the full image.
                control.continuous_update = True
            rows.append(control)
        controls = w.VBox(rows, layout=w.Layout(width="400px", min_width="400px", flex="0 0 400px", overflow_y="auto", max_height=f"{max(self.scene.image.height, 400)}px"))
        self.widget = w.HBox([controls, w.VBox([self.image, self.status, self.explanation])])
        self._clicks = None
        try:
            from ipyevents import Event

            self._clicks = Event(source=self.image, watched_events=["click"])
            self._clicks.on_dom_event(self._clicked)
        except ImportError:
            self.explanation.value = "<i>install ipyevents to explain pixels by clicking</i>"
        self.refresh()

    @staticmethod
    def _make(w: Any, label: str, spec: Any) -> Any:
        kind = spec[0]
        style = {"description_width": "150px"}
        layout = w.Layout(width="380px")
        if kind == "choice":
            return w.Dropdown(options=list(spec[2]), value=spec[1], description=label, style=style, layout=layout)
        if kind == "bool":
            return w.Checkbox(value=spec[1], description=label, style=style, layout=layout, indent=False)
        _, value, lo, hi, step, _scale = spec
        return w.FloatSlider(value=value, min=lo, max=hi, step=step, description=label, style=style, layout=layout, readout_format=".2f")

    def _changed(self, path: List[Any], kind: str, scale: Optional[Callable[[float], Any]] = None) -> Callable[[Dict[str, Any]], None]:
        def on_change(change: Dict[str, Any]) -> None:
            value = change["new"] if scale is None else scale(change["new"])
            try:
                self.scene._doc.set(path, value)
            except Error as e:
                self.status.value = f"<span style='color:#b00'>{html.escape(str(e))}</span>"
                return
            self.refresh(preview=kind == "float")
            if kind == "float":
                self._schedule_full()

        return on_change

    def _schedule_full(self) -> None:
        # The full image follows once the slider has rested for a moment.
        timer = getattr(self, "_timer", None)
        if timer is not None:
            timer.cancel()
        self._timer = threading.Timer(0.3, self.refresh)
        self._timer.daemon = True
        self._timer.start()

    def refresh(self, preview: bool = False) -> None:
        """Renders the scene (a preview at 1/PREVIEW_SCALE size if asked) into the image."""
        with self._lock:
            image = self.scene.image
            options: Dict[str, Any] = {}
            if preview:
                options = {"width": max(1, image.width // PREVIEW_SCALE), "height": max(1, image.height // PREVIEW_SCALE), "samples": 1}
            try:
                r = render(self.scene, **options)
            except Error as e:
                self.status.value = f"<span style='color:#b00'>{html.escape(str(e))}</span>"
                return
            self.image.value = r.png()
            self.renders += 1
            s = r.stats
            kind = "preview" if preview else "image"
            self.status.value = f"<span class='illume-{kind}'>{s['width']}×{s['height']} {kind}, {s['backend']}/{s['shading']}, {1000 * s['seconds']:.0f} ms</span>"

    def _clicked(self, event: Dict[str, Any]) -> None:
        # ipyevents gives the click relative to the image element, in CSS
        # pixels of the element as shown; scale to the image's pixels.
        shown_w = event.get("boundingRectWidth") or self.scene.image.width
        shown_h = event.get("boundingRectHeight") or self.scene.image.height
        x = int(event["relativeX"] * self.scene.image.width / shown_w)
        y = int(event["relativeY"] * self.scene.image.height / shown_h)
        self.explain_pixel(x, y)

    def explain_pixel(self, x: int, y: int) -> Dict[str, Any]:
        """Explains pixel (x, y) into the panel below the image; returns the dict."""
        x = min(max(x, 0), self.scene.image.width - 1)
        y = min(max(y, 0), self.scene.image.height - 1)
        e = explain(self.scene, x, y)
        self.explanation.value = _explanation_html(e)
        return e


def _fmt(v: Any) -> str:
    if isinstance(v, list):
        return "(" + ", ".join(_fmt(x) for x in v) + ")"
    if isinstance(v, float):
        return f"{v:.4g}"
    return html.escape(str(v))


def _explanation_html(e: Dict[str, Any]) -> str:
    x, y = e["pixel"]
    parts = [f"<b class='illume-pixel'>pixel ({x}, {y})</b>: rgb8 <code class='illume-rgb8'>{_fmt(e['rgb8'])}</code>, value {_fmt(e['value'])}"]
    for i, s in enumerate(e["samples"][:1]):
        hit = s["hit"]
        if hit is None:
            parts.append("sample misses every object: the background")
            continue
        parts.append(f"object {hit['object']}, P = {_fmt(hit['position'])}, N = {_fmt(hit['normal'])}, z_o = {_fmt(hit['depth'])}")
        terms = s["terms"]
        parts.append("terms: " + ", ".join(f"{k} {_fmt(v)}" for k, v in terms.items()))
        for light in s["lights"]:
            parts.append(
                f"light {light['index']}: d = {_fmt(light['distance'])}, f_att = {_fmt(light['attenuation'])}, "
                f"N·L = {_fmt(light['n_dot_l'])}, diffuse {_fmt(light['diffuse'])}, specular {_fmt(light['specular'])}"
            )
        if s.get("depth_cue"):
            cue = s["depth_cue"]
            parts.append(f"depth cue: z = {_fmt(cue['z'])}, s_o = {_fmt(cue['s'])}")
    if len(e["samples"]) > 1:
        parts.append(f"({len(e['samples'])} samples; the first shown)")
    return "<div style='font-family:monospace;font-size:12px'>" + "<br>".join(parts) + "</div>"


def explore(scene: Scene, width: Optional[int] = None, height: Optional[int] = None) -> Any:
    """Sliders for the scene's parameters beside its image, re-rendered as
    they move, and a clicked pixel's explanation. The scene is copied: the
    one passed in is not changed. Returns the widget to display (its
    ``.explorer`` attribute is the :class:`Explorer`)."""
    explorer = Explorer(scene, width=width, height=height)
    explorer.widget.explorer = explorer
    return explorer.widget
