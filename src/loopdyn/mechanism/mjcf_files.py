"""The files an MJCF model makes MuJoCo read (the model, its ``<include>``s, its
assets), checked and recorded as the run's inputs before MuJoCo opens any."""

from __future__ import annotations

from pathlib import Path

from ..errors import InputError


ASSET_FILES = {"mesh": ("file",), "hfield": ("file",), "skin": ("file",),
               "texture": ("file", "fileright", "fileleft", "fileup", "filedown",
                           "filefront", "fileback")}


def model_files(path: Path) -> list[Path]:
    """Every file an MJCF model makes MuJoCo read: the file, its ``<include>``s (each
    relative to the main file's folder, as MuJoCo resolves them, recursively) and the
    files its assets name (``<compiler meshdir texturedir assetdir>``), each checked as
    an input (a regular file within the size bound: never a FIFO that would block
    MuJoCo) and recorded as one, so that no output of the run replaces it.

    Raises:
        InputError: A file that is missing, not a regular file or too large, or XML
            that does not parse (the file named).
    """
    from xml.etree import ElementTree

    from ..fileutil import check_input, read_input

    folder = path.parent
    files, trees, todo = [], [], [(path, "")]
    while todo:
        p, what = todo.pop(0)
        if any(p == f for f in files):
            continue
        text = read_input(p)
        files.append(p)
        try:
            root = ElementTree.fromstring(text)
        except ElementTree.ParseError as err:
            raise InputError(str(p), f"line {err.position[0]}", "malformed XML: "
                             f"{str(err).split(':')[0]}") from None
        trees.append(root)
        if len(files) > 1000:
            raise InputError(str(path), None, "more than 1000 <include>d files")
        for inc in root.iter("include"):
            name = inc.get("file")
            if name:
                todo.append((_beside(folder, name), "include file"))
    dirs = {"meshdir": "", "texturedir": ""}
    for root in trees:
        for comp in root.iter("compiler"):
            if comp.get("assetdir") is not None:
                dirs["meshdir"] = dirs["texturedir"] = comp.get("assetdir")
            for key in dirs:
                if comp.get(key) is not None:
                    dirs[key] = comp.get(key)
    for root in trees:
        for tag, attrs in ASSET_FILES.items():
            sub = dirs["texturedir"] if tag == "texture" else dirs["meshdir"]
            for el in root.iter(tag):
                for a in attrs:
                    name = el.get(a)
                    if name:
                        p = _beside(_beside(folder, sub) if sub else folder, name)
                        files.append(check_input(p, f"{tag} file"))
    return files


def _beside(folder: Path, name: str) -> Path:
    p = Path(name)
    return p if p.is_absolute() else folder / p
