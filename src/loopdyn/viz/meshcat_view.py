"""Thin meshcat adapter: send a :class:`~loopdyn.viz.scene.Scene`, write or serve it.

meshcat is imported inside the functions (style 2.11). Three ways out:

- :func:`send_scene` draws a scene in any ``meshcat.Visualizer`` (objects, camera, and an
  animation clock in seconds, so that the browser plays it at true speed, with meshcat's
  own play / pause / time scrubber / loop controls under "Open Controls → Animations");
- :func:`static_html` gives one self-contained page (meshcat's viewer script inlined,
  no network needed) without starting any server: a recording window keeps the scene
  tree exactly as meshcat's server does and writes the page its ``get_scene`` writes,
  plus a legend, a time read-out, and ``#t=SECONDS`` in the URL to open at that time,
  paused;
- :func:`serve` starts meshcat's server on a local port and draws the scene there.
"""

from __future__ import annotations

import html
import json
import os

import numpy as np

from ..defaults import DEFAULT_PORT  # noqa: F401  (re-exported)
from .scene import Scene, Shape, plate_mesh

ROOT = "loopdyn"  # everything drawn lives under /meshcat/loopdyn
ANIMATION_NODE = "loopdyn_animation"  # where the animation is kept, after the objects
HOST = "127.0.0.1"


def _zmqserver():
    """meshcat's server module (for its page script and command encoding), imported
    without its pyzmq deprecation warning."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        from meshcat.servers import zmqserver
    return zmqserver


def _hex(rgb: tuple[float, ...] | np.ndarray) -> int:
    r, g, b = (round(255 * float(np.clip(c, 0.0, 1.0))) for c in rgb[:3])
    return (r << 16) | (g << 8) | b


def _rx(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    H = np.eye(4)
    H[1:3, 1:3] = [[c, -s], [s, c]]
    return H


def _geometry(shape: Shape):
    """(meshcat geometry, 4x4 from the shape frame to the meshcat object frame)."""
    import meshcat.geometry as mg

    if shape.vertices is not None:  # a shape carrying its own triangles (meshes, capsules)
        return mg.TriangularMeshGeometry(shape.vertices, shape.faces), np.eye(4)
    if shape.kind == "box":
        return mg.Box(list(shape.size)), np.eye(4)
    if shape.kind == "sphere":
        return mg.Sphere(shape.size[0]), np.eye(4)
    if shape.kind == "cylinder":  # meshcat's cylinders are along y, URDF's along z
        return mg.Cylinder(shape.size[1], shape.size[0]), _rx(np.pi / 2)
    if shape.kind == "plate":
        V, F = plate_mesh(shape)
        return mg.TriangularMeshGeometry(V, F), np.eye(4)
    raise ValueError(f"unknown shape kind {shape.kind!r}")


def _view_shift(scene: Scene) -> np.ndarray | None:
    """For a scene that frames its whole motion (``view_bounds``, mechanisms): the
    translation taking its centre to the origin, where meshcat's orbit controls look
    (the drawing and its floor grid are moved by it; None for other scenes)."""
    view = getattr(scene, "view_bounds", None)
    if view is None:
        return None
    lo, hi = view()
    shift = np.eye(4)
    shift[:3, 3] = -0.5 * (lo + hi)
    return shift


def _camera(scene: Scene) -> tuple[np.ndarray, list[float]]:
    """(translation of /Cameras/default, camera position in its rotated frame)."""
    view = getattr(scene, "view_bounds", None)  # a scene may frame its whole motion
    lo, hi = view() if view is not None else scene.bounds(0)
    centre = np.zeros(3) if view is not None else 0.5 * (lo + hi)  # see _view_shift
    radius = max(0.5 * float(np.linalg.norm(hi - lo)), 1e-2)
    direction = np.array([1.0, -0.72, 0.5])
    offset = direction / np.linalg.norm(direction) * 2.0 * radius
    rig = np.eye(4)
    rig[:3, 3] = centre
    # the camera's parent is rotated by Rx(pi/2): world (x, y, z) is local (x, z, -y)
    return rig, [float(offset[0]), float(offset[2]), float(-offset[1])]


def send_scene(vis, scene: Scene, *, loop: bool = True, play: bool = True) -> None:
    """Draw ``scene`` in the meshcat visualizer ``vis`` (objects, camera, animation)."""
    import meshcat.animation as ma
    import meshcat.geometry as mg
    from meshcat.commands import SetAnimation

    vis["/Background"].set_property("top_color", [1.0, 1.0, 1.0])
    vis["/Background"].set_property("bottom_color", [0.80, 0.83, 0.87])
    vis["/Axes"].set_property("visible", False)
    s = scene.length / 1.5  # grid cells of a third of the robot's radius
    vis["/Grid"].set_transform(np.diag([s, s, s, 1.0]))  # its object lies in the xy plane
    rig, position = _camera(scene)
    vis["/Cameras/default"].set_transform(rig)
    vis["/Cameras/default/rotated/<object>"].set_property("position", position)

    root = vis[ROOT]
    shift = _view_shift(scene)
    if shift is not None:
        root.set_transform(shift)
        vis["/Grid"].set_transform(shift @ np.diag([s, s, s, 1.0]))
    for node in scene.nodes:
        nv = root[node.name]
        for shape in node.shapes:
            geom, fix = _geometry(shape)
            rgb = shape.rgba[:3] if node.colors is None else node.colors[0]
            material = mg.MeshPhongMaterial(color=_hex(rgb), opacity=float(shape.rgba[3]))
            nv[shape.name].set_object(geom, material)
            nv[shape.name].set_transform(shape.origin @ fix)
        nv.set_transform(node.poses[0])
    if not scene.animated:
        return
    anim = ma.Animation(default_framerate=1)  # key times in seconds: true speed
    t0 = float(scene.times[0])
    for i, t in enumerate(scene.times):
        with anim.at_frame(root, float(t) - t0) as frame:
            for node in scene.nodes:
                if node.name in ("base",):
                    continue
                frame[node.name].set_transform(node.poses[i])
                if node.colors is not None:
                    for shape in node.shapes:
                        frame[node.name][shape.name]["<object>"].set_property(
                            "material.color", "color", [float(c) for c in node.colors[i]])
    data = SetAnimation(anim, play=play, repetitions=float("inf") if loop else 1).lower()
    # kept at a node of its own, created after the objects: meshcat's server replays
    # its tree in that order to every browser that connects (the animation must come
    # after the objects whose colours it animates)
    data["path"] = vis[ANIMATION_NODE].path.lower()
    vis.window.send(_Lowered(data))


class _Lowered:
    """A meshcat command already lowered to plain data."""

    def __init__(self, data: dict) -> None:
        self.data = data

    def lower(self) -> dict:
        return self.data


# --- the offline page ---------------------------------------------------------------------
class RecordingWindow:
    """A meshcat window with no server: it keeps the scene tree as meshcat's server does
    (``meshcat.servers.zmqserver``) and writes the same self-contained page."""

    web_url = None

    def __init__(self) -> None:
        from meshcat.servers.tree import SceneTree

        self.tree = SceneTree()

    def send(self, command) -> None:
        import umsgpack
        from meshcat.servers.tree import SceneTree, find_node

        data = command.lower()
        packed = umsgpack.packb(data)
        path = [p for p in data["path"].split("/") if p]
        kind = data["type"]
        if kind == "delete":
            if path:
                find_node(self.tree, path[:-1]).pop(path[-1], None)
            else:
                self.tree = SceneTree()
            return
        node = find_node(self.tree, path)
        if kind == "set_object":
            node.object, node.properties = packed, []
        elif kind == "set_transform":
            node.transform = packed
        elif kind == "set_property":
            node.properties.append(packed)
        elif kind == "set_animation":
            node.animation = packed
        else:
            raise ValueError(f"command {kind!r} is not recorded")

    def commands(self) -> str:
        from meshcat.servers.tree import walk

        create_command = _zmqserver().create_command

        out = []
        for node in walk(self.tree):
            for blob in (node.object, *node.properties, node.transform, node.animation):
                if blob is not None:
                    out.append(create_command(blob))
        return "".join(out)

    def get_scene(self) -> str:
        """The page meshcat's server would write for this scene tree."""
        with open(os.path.join(_zmqserver().VIEWER_ROOT, "main.min.js"), encoding="utf-8") as fh:
            script = fh.read()
        return _PAGE.format(title="MeshCat", mainminjs=script, commands=self.commands(),
                            extra="")

    def close(self) -> None:
        pass


_PAGE = """<!DOCTYPE html>
<html>
    <head> <meta charset=utf-8> <title>{title}</title> </head>
    <body>
        <div id="meshcat-pane">
        </div>
        <script>
            {mainminjs}
        </script>
        <script>
            var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
            {commands}
        </script>
        <style>
            body {{margin: 0; }}
            #meshcat-pane {{
                width: 100vw;
                height: 100vh;
                overflow: hidden;
            }}
        </style>
        <script id="embedded-json"></script>
{extra}
    </body>
</html>
"""

_OVERLAY_CSS = """<style>
#loopdyn-info {position: absolute; left: 8px; top: 8px; padding: 6px 9px;
  font: 13px/1.35 sans-serif; color: #222; background: rgba(255,255,255,0.85);
  border-radius: 4px; max-width: 46vw; pointer-events: none;}
#loopdyn-info b {font-size: 14px;}
#loopdyn-legend {position: absolute; left: 8px; bottom: 8px; padding: 6px 9px;
  font: 12px/1.3 sans-serif; color: #222; background: rgba(255,255,255,0.85);
  border-radius: 4px; pointer-events: none;}
#loopdyn-legend .bar {height: 12px; width: 220px; margin: 4px 0 2px 0;
  border: 1px solid #666;}
#loopdyn-legend .ticks {display: flex; justify-content: space-between; width: 222px;
  font-size: 11px;}
#loopdyn-legend .over {display: inline-block; width: 12px; height: 12px;
  vertical-align: -2px; border: 1px solid #666;}
#loopdyn-legend table {font-size: 11px; border-collapse: collapse; margin-top: 3px;}
#loopdyn-legend td {padding: 0 6px 0 0;}
</style>"""

_CLOCK_JS = """<script>
(function () {
  var t0 = %(t0)s, animated = %(animated)s;
  var readout = document.getElementById("loopdyn-time");
  function wanted() {
    var m = /(?:^|[#&?])t=([0-9.eE+-]+)/.exec(location.hash + "&" + location.search);
    return m ? parseFloat(m[1]) : null;
  }
  function seek_when_loaded(t, tries) {
    var a = viewer.animator;
    if (!a.actions.length) {
      if (tries > 0) setTimeout(function () { seek_when_loaded(t, tries - 1); }, 25);
      return;
    }
    a.pause();
    a.seek(t - t0);
    a.display_progress(t - t0);
  }
  function tick() {
    if (readout && viewer.animator) {
      readout.textContent = "t = " + (t0 + viewer.animator.time).toFixed(2) + " s";
    }
    requestAnimationFrame(tick);
  }
  if (animated) {
    var t = wanted();
    if (t !== null) seek_when_loaded(t, 400);
    window.addEventListener("hashchange", function () {
      var t = wanted(); if (t !== null) seek_when_loaded(t, 400);
    });
    tick();
  }
})();
</script>"""


def _rgb_css(rgb) -> str:
    return "rgb(" + ",".join(str(round(255 * float(c))) for c in rgb) + ")"


def overlay_html(scene: Scene) -> str:
    """The page's legend and time read-out (HTML), drawn over the 3-D view."""
    parts = [_OVERLAY_CSS, '<div id="loopdyn-info">', f"<b>{html.escape(scene.robot)}</b>"]
    if scene.animated:
        t0, t1 = float(scene.times[0]), float(scene.times[-1])
        parts.append(f'<div><span id="loopdyn-time">t = {t0:.2f} s</span> of {t0:.3g} to '
                     f"{t1:.3g} s, true speed</div><div>play, pause, time, speed: Open "
                     "Controls &rarr; Animations</div>")
    else:
        parts.append("<div>home pose</div>")
    parts.append("</div>")
    legend = scene.legend
    if legend is not None:
        stops = ", ".join(f"{_rgb_css(c)} {100 * x:.0f}%" for x, c in legend.stops)
        parts.append('<div id="loopdyn-legend">actuated links coloured by '
                     "|effort| / actuator limit"
                     f'<div class="bar" style="background: linear-gradient(to right, '
                     f'{stops});"></div>'
                     '<div class="ticks"><span>0</span><span>50%</span><span>100%</span></div>'
                     f'<span class="over" style="background: {_rgb_css(legend.over)}"></span>'
                     " above the limit<table><tr><td>"
                     f"{'leg' if legend.names is None else 'joint'}</td><td>limit</td>"
                     "<td>peak</td></tr>")
        for j in range(len(legend.limits)):
            src = (legend.source if legend.from_urdf[j]
                   else f"largest |f|: no {legend.source} limit")
            label = j + 1 if legend.names is None else html.escape(legend.names[j])
            parts.append(f"<tr><td>{label}</td><td>{legend.limits[j]:.6g} "
                         f"{legend.units[j]} ({src})</td><td>{100 * legend.peak[j]:.0f}%"
                         "</td></tr>")
        parts.append("</table></div>")
    t0 = float(scene.times[0])
    parts.append(_CLOCK_JS % {"t0": json.dumps(t0),
                              "animated": "true" if scene.animated else "false"})
    return "\n".join(parts)


def static_html(scene: Scene, *, loop: bool = True) -> str:
    """One self-contained HTML page showing ``scene`` (no server, no network needed).

    With an animation, ``page.html#t=1.5`` opens paused at t = 1.5 s (trajectory time).
    """
    _zmqserver()  # meshcat.Visualizer imports it
    import meshcat

    window = RecordingWindow()
    vis = meshcat.Visualizer(window=window)
    send_scene(vis, scene, loop=loop)
    page = vis.static_html()
    title = f"loopdyn preview: {html.escape(scene.robot)}"
    page = page.replace("<title>MeshCat</title>", f"<title>{title}</title>", 1)
    marker = "</body>"
    k = page.rindex(marker)
    return page[:k] + overlay_html(scene) + "\n" + page[k:]


