"""What counts as a number in a setting: a real number, not a bool, not text."""

from __future__ import annotations

import dataclasses
import functools
import types
import typing

import numpy as np

from gaitstop.errors import SettingError


def is_real(value) -> bool:
    """Whether ``value`` is a real number (int, float, numpy), not a bool or a digit string."""
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)


def is_whole(value) -> bool:
    """Whether ``value`` is an integer (Python or numpy), not a bool."""
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool)


def check_field_types(settings) -> None:
    """Refuse a settings dataclass field of the wrong kind, before its ranges are checked.

    A field annotated ``float`` takes a real number, ``int`` a whole number,
    ``str`` text, ``float | None`` a real number or None, and a field annotated
    with a class (or ``class | None``) an instance of it; tuple fields are left
    to the class's own element checks.

    Raises
    ------
    SettingError
        Naming the field and the kind it takes (``"1.0"`` for a float, ``True``
        for an int, a dict for a weights object).
    """
    for name, hint, classes in _field_kinds(type(settings)):
        value = getattr(settings, name)
        if float in classes and is_real(value):
            continue
        if hint is float and not is_real(value):
            raise SettingError(name, value, "a real number")
        if hint is int and not is_whole(value):
            raise SettingError(name, value, "a whole number")
        if hint is str and not isinstance(value, str):
            raise SettingError(name, value, "text")
        if classes and not isinstance(value, classes):
            names = " or ".join(_kind_name(c) for c in classes)
            raise SettingError(name, value, f"a {names}")


@functools.cache
def _field_kinds(cls: type) -> tuple:
    """Per field of a dataclass: its name, type hint and the classes its value must be of
    (empty: a number, text or a tuple, checked otherwise). Read once per class."""
    hints = typing.get_type_hints(cls)
    kinds = []
    for field in dataclasses.fields(cls):
        hint = hints[field.name]
        allowed = typing.get_args(hint) if isinstance(hint, types.UnionType) else (hint,)
        allowed = tuple(typing.get_origin(c) or c for c in allowed)  # tuple[float, ...] → tuple
        if len(allowed) == 1:
            allowed = tuple(c for c in allowed if c not in (float, int, str))
        classes = tuple(c for c in allowed if isinstance(c, type) and c not in (int, str))
        kinds.append((field.name, hint, () if tuple in classes else classes))
    return tuple(kinds)


def _kind_name(kind: type) -> str:
    return {type(None): "None", float: "real number"}.get(kind, kind.__name__)
