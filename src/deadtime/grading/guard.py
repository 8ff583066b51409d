"""Library functions out of reach while a check observes the student's code.

An exercise that asks for something the library already computes (the ZOH
model that :func:`deadtime.c2d` returns, the margins of
:func:`deadtime.margins`...) names those functions in its check
(``grading.check(..., library=["deadtime.c2d"])``).  While the check calls
the student's code, :func:`out_of_reach` makes each of them raise
``LibraryOutOfReach`` instead of answering.  It replaces the *code* of the
function object, so every way of reaching it fails alike: ``dt.c2d``,
``from deadtime.discretize import c2d``, an alias saved earlier, a default
argument, and the library's own internal calls (a ZOH obtained through
:func:`deadtime.simulate` is blocked as well).  A class is blocked by its
``__init__``.  Objects whose code cannot be replaced (C functions, closures)
are replaced where they are found instead: as attributes of their module
or class.  Everything is restored when the block ends.

This file is also sent, as text, inside the cells the grader runs in a
student's kernel, so it only uses the standard library and defines nothing
that the student's own code could have replaced beforehand.
"""

from __future__ import annotations

import contextlib
import importlib
import types

__all__ = ["out_of_reach", "resolve"]


def resolve(path: str):
    """Return ``(owner, attribute, object)`` for a dotted path such as ``"deadtime.GPC.solve_qp"``.

    The longest importable prefix of ``path`` is imported; the rest is
    looked up attribute by attribute.

    Parameters
    ----------
    path : str
        A dotted path: a module, then attributes.

    Returns
    -------
    tuple
        The object that holds the last attribute, its name, and the object.

    Raises
    ------
    ValueError
        If the path names nothing.

    Examples
    --------
    >>> from deadtime.grading.guard import resolve
    >>> owner, name, obj = resolve("deadtime.c2d")
    >>> name, obj.__name__
    ('c2d', 'c2d')
    """
    parts = str(path).split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        owner, name = None, parts[cut - 1]
        for attr in parts[cut:]:
            if not hasattr(obj, attr):
                raise ValueError(f"{path!r} names nothing: {'.'.join(parts[:cut])} has no attribute {attr!r}")
            owner, name, obj = obj, attr, getattr(obj, attr)
        if owner is None:
            raise ValueError(f"{path!r} is a module; name a function or class inside it")
        return owner, name, obj
    raise ValueError(f"{path!r} names nothing importable")


def _message(path: str) -> str:
    return (f"{path} is out of reach in this exercise: the exercise asks you to compute this yourself "
            "(the grader blocks the library's version while it checks your code)")


def _blocker_code(path: str):
    src = ("def blocked(*args, **kwargs):\n"
           f"    raise type('LibraryOutOfReach', (Exception,), {{}})({_message(path)!r})\n")
    namespace: dict = {}
    exec(compile(src, f"<out of reach: {path}>", "exec"), namespace)   # a literal template, no user text
    return namespace["blocked"]


@contextlib.contextmanager
def out_of_reach(paths):
    """Make the functions and classes at ``paths`` raise ``LibraryOutOfReach`` inside the block.

    Parameters
    ----------
    paths : iterable of str
        Dotted paths (``"deadtime.c2d"``, ``"deadtime.GPC"``,
        ``"control.sample_system"``).

    Yields
    ------
    None

    Raises
    ------
    ValueError
        If a path names nothing.

    Examples
    --------
    >>> import deadtime as dt
    >>> from deadtime.grading.guard import out_of_reach
    >>> alias = dt.c2d
    >>> with out_of_reach(["deadtime.c2d"]):
    ...     try:
    ...         alias(dt.fopdt(1, 1, 0), 0.1)
    ...     except Exception as exc:
    ...         print(type(exc).__name__)
    LibraryOutOfReach
    >>> alias(dt.fopdt(1, 1, 0), 0.1).d     # back to normal
    0
    """
    undo = []
    try:
        for path in paths:
            owner, name, obj = resolve(path)
            blocker = _blocker_code(path)
            func = obj
            if isinstance(obj, type):
                func = obj.__dict__.get("__init__")
            elif isinstance(obj, property):
                func = obj.fget
            func = getattr(func, "__func__", func)            # classmethods, bound methods
            if isinstance(func, types.FunctionType) and not func.__code__.co_freevars:
                undo.append((func, "__code__", func.__code__))
                func.__code__ = blocker.__code__
            elif isinstance(obj, type):
                undo.append((obj, "__init__", obj.__dict__.get("__init__")))
                obj.__init__ = blocker
            elif isinstance(obj, property):
                undo.append((owner, name, obj))
                setattr(owner, name, property(blocker))
            else:
                undo.append((owner, name, obj))
                setattr(owner, name, blocker)
        yield
    finally:
        for target, attr, old in reversed(undo):
            if old is None:
                with contextlib.suppress(AttributeError, TypeError):
                    delattr(target, attr)
            else:
                setattr(target, attr, old)
