"""Where a URDF's mesh files are, inside the robot's own folders only.

The viewer draws the meshes; the foot's geometry (:mod:`gaitstop.model.foot_geometry`)
reads their vertices. A mesh is only ever read from the folders the robot
came with (:func:`gaitstop.model.loader.mesh_roots`) or example-robot-data's.
"""

from __future__ import annotations

from pathlib import Path

from gaitstop.model.catalogue import example_robot_data_file


def resolve_mesh(filename: str, roots: tuple = ()) -> Path | None:
    """The mesh file a URDF names, if it lies inside the robot's own folders.

    ``file://`` and absolute paths, paths relative to the URDF's folder
    (``roots[0]``), ``package://<name>/…`` of a root folder called ``name`` or
    holding one (``package_dirs``),
    and example-robot-data's ``package://example-robot-data/…`` (inside its
    installed share folder). Any path that resolves outside ``roots`` (and
    example-robot-data's folder) is None: it is not read.

    Parameters
    ----------
    filename : str
        The URDF's ``<mesh filename>``.
    roots : tuple of pathlib.Path
        :attr:`~gaitstop.model.planar_chain.PlanarChain.mesh_roots`.
    """
    allowed = [Path(root).resolve() for root in roots]
    if filename.startswith("file://"):
        filename = filename[len("file://") :]
    if filename.startswith("package://"):
        package, _, relative = filename[len("package://") :].partition("/")
        if package == "example-robot-data":
            share = example_robot_data_file("cmeel.prefix/share/example-robot-data").resolve()
            path, allowed = share / relative, [*allowed, share]
        else:  # a root that is the package, or a folder holding it
            holders = [root / package for root in allowed if (root / package).is_dir()]
            named = [root for root in allowed if root.name == package] + holders
            if not named:
                return None
            path = named[0] / relative
    else:
        path = Path(filename)
        if not path.is_absolute():
            if not allowed:
                return None
            path = allowed[0] / path
    path = path.resolve()
    inside = any(path.is_relative_to(root) for root in allowed)
    return path if inside and path.is_file() else None
