"""Pictures of a robot and its motion: a plain-data scene, a meshcat adapter, plots.

- :mod:`loopdyn.viz.scene`: ``build_scene(robot, traj, efforts)`` -> :class:`Scene`
  (named shapes and one world pose per frame per node; no meshcat, no browser).
- :mod:`loopdyn.viz.meshcat_view`: sends a :class:`Scene` to a meshcat viewer, writes
  the self-contained page (``static_html``); :mod:`loopdyn.viz.served` serves it
  (``serve``).
- :mod:`loopdyn.viz.mechanism_scene` (with :mod:`~loopdyn.viz.visuals` and
  :mod:`~loopdyn.viz.meshes`): any mechanism as a :class:`Scene`.
- :mod:`loopdyn.viz.plots`: matplotlib figures of efforts, joint travel and the pose.
"""

from .scene import Node, Scene, Shape, build_scene

__all__ = ["Node", "Scene", "Shape", "build_scene"]
