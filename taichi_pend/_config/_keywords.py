"""Keyword arguments from the configuration dataclasses' fields: the TOML key of a field
(:func:`toml_key`), the check of unknown keywords (:func:`keywords_checked`), routing a
function's keywords to its dataclasses (:func:`route_keywords`) and its signature from them
(:func:`keyword_signature`)."""

from __future__ import annotations

import dataclasses
import difflib
import functools
import inspect

from .._validation import shown

__all__ = ["keyword_signature", "keywords_checked", "route_keywords", "toml_key", "unknown_keyword"]

def toml_key(kind: str, **more) -> dict:
    """Field metadata: how the field is written in a TOML scan file (see ``_scan._scanfile``)."""
    return {"toml": kind, **more}


def unknown_keyword(function: str, key: str, valid) -> TypeError:
    """The TypeError of an unexpected keyword argument ``key`` of ``function``, naming the
    closest of ``valid`` (or all of them)."""
    valid = list(valid)
    close = difflib.get_close_matches(key, valid, n=1)
    hint = f"; did you mean {close[0]!r}?" if close else f"; its keywords are {', '.join(valid)}"
    return TypeError(f"{function}() got an unexpected keyword argument {key!r}{hint}")


def keywords_checked(cls):
    """Class decorator for the dataclasses below: an unknown keyword raises :func:`unknown_keyword`'s
    TypeError (Python's own names no field to use instead)."""
    init = cls.__init__
    names = [f.name for f in dataclasses.fields(cls) if f.init]

    @functools.wraps(init)
    def __init__(self, *args, **kwargs):
        for key in kwargs:
            if key not in names:
                raise unknown_keyword(cls.__name__, key, names)
        init(self, *args, **kwargs)

    # the same dict, not a copy: a default changed through cls.__init__.__kwdefaults__ (as the
    # dataclass's own __init__ allows) reaches the __init__ that uses it
    __init__.__kwdefaults__ = init.__kwdefaults__
    cls.__init__ = __init__
    return cls


def route_keywords(function: str, kwargs: dict, **targets) -> dict:
    """Split ``kwargs`` by the fields of the dataclasses in ``targets`` (name -> (class, given
    instance or None)) and build each: a given instance is updated with its keywords
    (``dataclasses.replace``).  Returns name -> instance.  An unknown keyword raises TypeError
    naming the closest valid one."""
    owner = {f.name: name for name, (cls, _) in targets.items() for f in dataclasses.fields(cls)}
    unknown = [k for k in kwargs if k not in owner]
    if unknown:
        raise unknown_keyword(function, unknown[0], owner)
    for name, (cls, given) in targets.items():
        if given is not None and not isinstance(given, cls):
            raise TypeError(f"{function}(): {name}={shown(given)} must be a taichi_pend.{cls.__name__} "
                            f"(tp.{cls.__name__}(...)), or give its fields as keywords")
    out = {}
    for name, (cls, given) in targets.items():
        mine = {k: v for k, v in kwargs.items() if owner[k] == name}
        if given is None:
            out[name] = cls(**mine)
        else:  # a class may know better than dataclasses.replace how its fields depend on each other
            out[name] = given.replace(**mine) if hasattr(given, "replace") else dataclasses.replace(given, **mine)
    return out


def keyword_signature(function, *classes, leading=(), keywords=None) -> inspect.Signature:
    """``function``'s signature with the fields of ``classes`` spelled out as keyword-only
    parameters (after ``leading`` names of its own and ``keywords``, name -> default, that its
    ``**`` takes), for ``help()`` and editors."""
    own = inspect.signature(function).parameters
    params = [own[name] for name in leading]
    params += [inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY, default=default)
               for name, default in (keywords or {}).items()]
    seen = set(leading) | set(keywords or {})
    for cls in classes:
        for f in dataclasses.fields(cls):
            if f.name in seen:
                continue
            seen.add(f.name)
            default = f.default if f.default is not dataclasses.MISSING else inspect.Parameter.empty
            params.append(inspect.Parameter(f.name, inspect.Parameter.KEYWORD_ONLY, default=default))
    params += [p for name, p in own.items() if name not in seen and p.kind is not inspect.Parameter.VAR_KEYWORD]
    return inspect.Signature(params)

