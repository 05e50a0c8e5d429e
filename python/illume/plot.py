"""Matplotlib figures of the model's functions, sampled by the renderer's own
code exactly as ``illume plot`` samples them: f_att(d) of each light, s_o(z)
of the depth cue, and the linear intensity along one row of the image.

Each function returns a ``matplotlib.figure.Figure``; :func:`chart` gives
the same data as plain Python (panels, axes, series of points) for other
plotting libraries.
"""

from __future__ import annotations

from typing import Any, Dict, Optional

from ._scene import Scene, overrides_json

_DASHES = {"solid": "-", "dashed": "--", "dotted": ":", "markers": "none"}


def chart(scene: Scene, kind: str, row: Optional[int] = None, **overrides: Any) -> Dict[str, Any]:
    """The chart ``illume plot KIND`` draws, as data: ``title``, and
    ``panels``, each with ``title``, ``x`` and ``y`` (label, min, max, log),
    ``guides`` (vertical, value, label), ``series`` (label, color, width,
    stroke, points) and ``notes``. ``kind`` is ``"attenuation"``,
    ``"depth-cue"`` or ``"scanline"``."""
    return scene._doc.chart(kind, overrides_json(overrides), row)


def figure(data: Dict[str, Any]) -> Any:
    """A matplotlib Figure of :func:`chart`'s data."""
    import matplotlib.pyplot as plt

    panels = data["panels"]
    width = max(data["width"] / 100.0, 4.0)
    height = max(data["height"] / 100.0, 3.0)
    fig, axes = plt.subplots(1, len(panels), figsize=(width, height), squeeze=False)
    fig.suptitle(data["title"])
    for ax, panel in zip(axes[0], panels):
        ax.set_title(panel["title"], fontsize="medium")
        for axis, set_label, set_scale, set_lim in (
            (panel["x"], ax.set_xlabel, ax.set_xscale, ax.set_xlim),
            (panel["y"], ax.set_ylabel, ax.set_yscale, ax.set_ylim),
        ):
            label, lo, hi, log = axis
            set_label(label)
            set_scale("log" if log else "linear")
            set_lim(lo, hi)
        for vertical, value, label in panel["guides"]:
            line = ax.axvline if vertical else ax.axhline
            line(value, color="0.6", linewidth=0.8, linestyle="--")
            if label:
                if vertical:
                    ax.annotate(label, (value, 1.0), xycoords=("data", "axes fraction"), fontsize="small", color="0.4", rotation=90, va="top", ha="right")
                else:
                    ax.annotate(label, (1.0, value), xycoords=("axes fraction", "data"), fontsize="small", color="0.4", va="bottom", ha="right")
        for s in panel["series"]:
            xs = [p[0] for p in s["points"]]
            ys = [p[1] for p in s["points"]]
            markers = s["stroke"] == "markers"
            ax.plot(
                xs,
                ys,
                label=s["label"] or None,
                color=s["color"],
                linewidth=s["width"] * 0.75,
                linestyle=_DASHES[s["stroke"]],
                marker="o" if markers else None,
                markersize=4 if markers else None,
            )
        if any(s["label"] for s in panel["series"]):
            ax.legend(fontsize="small")
        if panel["notes"]:
            ax.text(0.02, 0.02, "\n".join(panel["notes"]), transform=ax.transAxes, fontsize="x-small", va="bottom", color="0.3")
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    return fig


def attenuation(scene: Scene, **overrides: Any) -> Any:
    """f_att(d) of every point and spot light of the scene, with the guard
    near d = 0, over the distances its objects lie at (``illume plot attenuation``)."""
    return figure(chart(scene, "attenuation", **overrides))


def depth_cue(scene: Scene, **overrides: Any) -> Any:
    """s_o(z) of the scene's depth cue beside the linear and sigmoid
    curves, with its objects' depths marked (``illume plot depth-cue``)."""
    return figure(chart(scene, "depth-cue", **overrides))


def scanline(scene: Scene, row: Optional[int] = None, **overrides: Any) -> Any:
    """The linear, unclamped R, G, B along image row ``row`` (default the
    middle) of the scene rendered with ``overrides`` (e.g. ``shading="gouraud"``)."""
    return figure(chart(scene, "scanline", row=row, **overrides))


def images(results: Any, titles: Optional[Any] = None, encoding: Optional[str] = None, columns: Optional[int] = None) -> Any:
    """A figure of rendered images side by side (a grid with ``columns``),
    each shown at its 8-bit codes (the PNG's), titled."""
    import matplotlib.pyplot as plt

    items = list(results)
    n = len(items)
    columns = columns or n
    rows = (n + columns - 1) // columns
    fig, axes = plt.subplots(rows, columns, figsize=(3.2 * columns, 3.0 * rows), squeeze=False)
    for i, ax in enumerate(axes.flat):
        ax.axis("off")
        if i < n:
            ax.imshow(items[i].to_uint8(encoding))
            if titles is not None:
                ax.set_title(list(titles)[i], fontsize="medium")
    fig.tight_layout()
    return fig
