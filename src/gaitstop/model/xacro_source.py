"""A xacro robot description expanded to URDF text (xacrodoc), its arguments checked first."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from gaitstop.errors import SettingError, XacroError
from gaitstop.model.urdf_tree import XACRO_NAMESPACE

XACRO_SUFFIX = ".xacro"


def is_xacro(text: str, path: Path | None) -> bool:
    """Whether a description is xacro source: a ``*.xacro`` file, or text using the namespace."""
    if path is not None and Path(path).suffix == XACRO_SUFFIX:
        return True
    return XACRO_NAMESPACE.strip("{}") in text


def xacro_arguments(arguments: Mapping | None) -> dict[str, str]:
    """``arguments`` as xacro's ``name:=value`` pairs (numbers written as text).

    Raises
    ------
    SettingError
        Not a mapping of names to text or numbers.
    """
    if arguments is None:
        return {}
    if not isinstance(arguments, Mapping):
        raise SettingError("xacro_args", arguments, "a mapping of argument names to values")
    checked = {}
    for name, value in arguments.items():
        if not (isinstance(name, str) and name.strip()):
            raise SettingError("xacro_args", name, "argument names are non-empty text")
        if isinstance(value, bool) or not isinstance(value, (str, int, float)):
            raise SettingError(f"xacro_args[{name!r}]", value, "text or a number")
        checked[name] = str(value)
    return checked


def expand_xacro(text: str, label: str, path: Path | None, arguments: Mapping[str, str]) -> str:
    """The URDF text of a xacro description (``package://`` URIs left as they are).

    A file's includes resolve from its own folder, text's from the working
    folder; ``$(find pkg)`` through xacrodoc's package search. xacro keeps
    its file stack in module globals: one expansion at a time per process,
    and the stack is emptied after each (else a later xacrodoc expansion
    in the process resolves its includes from this file's folder).

    Raises
    ------
    XacroError
        xacro failed: a missing argument, an unknown macro, bad XML; the
        message is xacro's own, which names it.
    """
    import xacro
    from xacrodoc import XacroDoc  # also sets up $(find pkg) without ROS

    try:
        if path is not None:
            document = xacro.process_file(str(path), mappings=dict(arguments))
            return document.toprettyxml(indent="  ")
        xacro.init_stacks(None)  # relative includes from the working folder, not a last file's
        document = XacroDoc.from_string(text, subargs=dict(arguments), resolve_packages=False)
        return document.to_urdf_string()
    except Exception as error:  # xacro raises XacroException, RuntimeError, XML errors …
        reason = " ".join(str(error).split()) or type(error).__name__  # one line
        raise XacroError(label, reason) from error
    finally:
        xacro.init_stacks(None)
