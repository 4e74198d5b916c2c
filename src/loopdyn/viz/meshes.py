"""The shapes of a mechanism's preview: capsules, ellipsoids and inertia boxes as
triangle meshes, and mesh files (STL, OBJ, COLLADA) found and read."""


from __future__ import annotations

import itertools
import os
import re
import urllib.parse
from pathlib import Path

import numpy as np

from ..spatial import Array
from .scene import LINK_RGBA, Shape


INERTIA_SHAPE = "inertia"  # the name of a link's inertia box
SEGMENTS = 24  # around the axis of a capsule or an ellipsoid


# --- geometry -------------------------------------------------------------------------
def homogeneous(R: Array | None = None, p: Array | None = None) -> Array:
    H = np.eye(4)
    if R is not None:
        H[:3, :3] = R
    if p is not None:
        H[:3, 3] = p
    return H


def _lathe(profile: list[tuple[float, float]], segments: int = SEGMENTS
           ) -> tuple[Array, Array]:
    """A closed surface of revolution about z from its profile (radius, z), top to
    bottom, starting and ending on the axis (radius 0): (vertices, faces), faces
    counter-clockwise seen from outside."""
    ang = 2.0 * np.pi * np.arange(segments) / segments
    verts: list[Array] = []
    rings: list[list[int]] = []
    for r, z in profile:
        if r == 0.0:
            rings.append([len(verts)])
            verts.append(np.array([0.0, 0.0, z]))
        else:
            rings.append(list(range(len(verts), len(verts) + segments)))
            verts.extend(np.column_stack([r * np.cos(ang), r * np.sin(ang),
                                          np.full(segments, z)]))
    faces = []
    for a, b in itertools.pairwise(rings):
        for k in range(segments):
            k1 = (k + 1) % segments
            if len(a) == 1:
                faces.append((a[0], b[k], b[k1]))
            elif len(b) == 1:
                faces.append((b[0], a[k1], a[k]))
            else:
                faces.append((a[k], b[k], b[k1]))
                faces.append((a[k], b[k1], a[k1]))
    return np.array(verts), np.array(faces, dtype=np.int64)


def capsule_mesh(radius: float, length: float, rings: int = 6) -> tuple[Array, Array]:
    """A capsule along z: a cylinder of ``length`` between two half-spheres of
    ``radius``, centred on the origin (URDF's and MuJoCo's convention)."""
    half = 0.5 * length
    phi = np.linspace(0.5 * np.pi, 0.0, rings + 1)
    top = [(radius * np.cos(p), half + radius * np.sin(p)) for p in phi]
    bottom = [(r, -z) for r, z in reversed(top)]
    top[0] = (0.0, half + radius)
    bottom[-1] = (0.0, -half - radius)
    return _lathe(top + bottom)


def ellipsoid_mesh(radii: Array, rings: int = 12) -> tuple[Array, Array]:
    """An ellipsoid of semi-axes ``radii`` along x, y, z."""
    phi = np.linspace(0.5 * np.pi, -0.5 * np.pi, rings + 1)
    profile = [(0.0 if k in (0, rings) else float(np.cos(p)), float(np.sin(p)))
               for k, p in enumerate(phi)]
    V, F = _lathe(profile)
    return V * np.asarray(radii, dtype=float), F


def inertia_box(mass: float, com: Array, inertia: Array,
                rgba: tuple[float, float, float, float] = LINK_RGBA,
                name: str = INERTIA_SHAPE) -> Shape | None:
    """The box of uniform density with this mass and rotational inertia (about the
    centre of mass ``com``, in the link frame's axes): edges along the principal axes,
    lengths ``a_i = sqrt(6 (I_1 + I_2 + I_3 - 2 I_i) / m)``. None for no mass or no
    inertia (a point mass)."""
    m = float(mass)
    I = 0.5 * (np.asarray(inertia, dtype=float) + np.asarray(inertia, dtype=float).T)
    if not (np.isfinite(m) and m > 0 and np.all(np.isfinite(I))):
        return None
    w, V = np.linalg.eigh(I)
    if np.linalg.det(V) < 0:
        V[:, 0] = -V[:, 0]
    edges = np.sqrt(np.clip(6.0 * (w.sum() - 2.0 * w) / m, 0.0, None))
    if not edges.max() > 0:
        return None
    edges = np.maximum(edges, 1e-3 * edges.max())  # a flat inertia: a thin plate
    return Shape(name, "box", tuple(float(e) for e in edges), rgba,
                 homogeneous(V, np.asarray(com, dtype=float)))


def shape_corners(shape: Shape) -> Array:
    """Corners (8, 3) of a box around ``shape``, in its node frame."""
    if shape.vertices is not None and len(shape.vertices):
        lo, hi = shape.vertices.min(axis=0), shape.vertices.max(axis=0)
    elif shape.kind == "box":
        hi = 0.5 * np.asarray(shape.size, dtype=float)
        lo = -hi
    elif shape.kind == "cylinder":
        hi = np.array([shape.size[0], shape.size[0], 0.5 * shape.size[1]])
        lo = -hi
    elif shape.kind == "sphere":
        hi = np.full(3, shape.size[0])
        lo = -hi
    elif shape.outline is not None:
        lo, hi = shape.outline.min(axis=0), shape.outline.max(axis=0)
    else:
        lo = hi = np.zeros(3)
    c = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                  for z in (lo[2], hi[2])])
    return c @ shape.origin[:3, :3].T + shape.origin[:3, 3]


# --- mesh files ----------------------------------------------------------------------
def resolve_mesh(filename: str, folder: str | os.PathLike[str]) -> Path | None:
    """The file a URDF ``<mesh filename>`` names, for a URDF in ``folder`` (None when
    no candidate exists, or for a network URL, which is never fetched)."""
    folder = Path(folder).resolve()
    candidates: list[Path] = []
    if filename.startswith("package://"):
        pkg, _, rel = filename[len("package://"):].partition("/")
        if not pkg:  # package:///file: a folder exported with its meshes beside the URDF
            candidates += [folder / rel, folder / "meshes" / rel]
        else:
            for d in (folder, *folder.parents):
                if d.name == pkg:
                    candidates.append(d / rel)
                candidates.append(d / pkg / rel)
            for p in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep):
                if p:
                    candidates += [Path(p) / pkg / rel] + (
                        [Path(p) / rel] if Path(p).name == pkg else [])
            candidates += [folder / rel, folder / Path(rel).name]
    elif filename.startswith("file://"):
        candidates.append(Path(urllib.parse.unquote(urllib.parse.urlparse(filename).path)))
    elif "://" in filename:
        return None
    else:
        p = Path(filename)
        candidates.append(p if p.is_absolute() else folder / p)
    for c in candidates:
        try:
            if c.is_file():
                return c.resolve()
        except (OSError, ValueError):
            continue
    return None


def _dae_unit(path: Path) -> float:
    """A COLLADA file's ``<unit meter>`` (1 when it gives none)."""
    with open(path, "rb") as fh:
        head = fh.read(65536).decode("utf-8", "replace")
    found = re.search(r"<unit\b[^>]*\bmeter\s*=\s*[\"']([^\"']+)[\"']", head)
    try:
        unit = float(found.group(1)) if found else 1.0
    except ValueError:
        return 1.0
    return unit if np.isfinite(unit) and unit > 0 else 1.0


def load_mesh(path: str | os.PathLike[str], scale: Array = (1.0, 1.0, 1.0)
              ) -> tuple[Array, Array, tuple[float, float, float, float] | None]:
    """A mesh file's triangles, its vertices as in the file times ``scale`` (times a DAE
    file's unit), and its own colour if it has one: (vertices, faces, rgba or None).

    Raises:
        ValueError: trimesh cannot read the file, or it holds no triangle.
    """
    import trimesh

    path = Path(path)
    try:
        mesh = trimesh.load(str(path), force="mesh", process=False)
    except Exception as err:  # noqa: BLE001 (trimesh raises whatever its readers raise)
        raise ValueError(" ".join(str(err).split())[:120] or type(err).__name__) from None
    V = np.asarray(getattr(mesh, "vertices", np.zeros((0, 3))), dtype=float)
    F = np.asarray(getattr(mesh, "faces", np.zeros((0, 3))), dtype=np.int64)
    if V.ndim != 2 or V.shape[1:] != (3,) or F.ndim != 2 or F.shape[1:] != (3,) \
            or not len(F):
        raise ValueError("no triangles in it")
    unit = _dae_unit(path) if path.suffix.lower() == ".dae" else 1.0
    V = V * (np.asarray(scale, dtype=float) * unit)
    rgba = None
    try:
        visual = mesh.visual
        if visual.kind in ("face", "vertex"):
            rgba = tuple(float(c) / 255.0 for c in visual.main_color)
        elif visual.kind == "texture" and visual.material is not None:
            rgba = tuple(float(c) / 255.0 for c in visual.material.main_color)
    except Exception:  # noqa: BLE001 (no usable colour information: the default colour)
        rgba = None
    return V, F, rgba
