"""Observations: the student's answers as plain data, the only thing a graded kernel sends back.

When the grader runs a check, the student's kernel evaluates what the check
asks for (a variable, or a function called on the check's inputs) and returns
the value *encoded* by :func:`encode` as tagged JSON: numbers, strings,
``None``, tuples, lists, dicts with string keys and numeric numpy arrays.
The grader's own process turns it back into Python values with
:func:`decode` and compares them with its references.  Nothing the kernel
sends is unpickled or evaluated, so a submission can report any answer it
likes, but it cannot run code in the grader or change how answers are
compared.

Anything else (a controller object, a figure...) is sent as an
:class:`Opaque` value that only knows its type name and a short ``repr``:
a check that needs more than that asks the kernel for a derived value
(e.g. ``student.evaluate("run(c).u_applied")``, read by :func:`evaluate`, never by ``eval``).

The same round trip is made when a student runs a check in JupyterLab, so a
check sees exactly the same values in both places.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from typing import Any

import numpy as np

__all__ = ["Opaque", "encode", "decode", "evaluate", "MAX_ELEMENTS"]

#: Most numbers (array elements and scalars together) one observation may hold.
MAX_ELEMENTS = 2_000_000
_MAX_DEPTH = 32
_MAX_STR = 100_000
_MAX_REPR = 200


@dataclasses.dataclass(frozen=True)
class Opaque:
    """A value the observation protocol does not transport: only its type name and a short repr.

    Parameters
    ----------
    type_name : str
        ``type(value).__name__`` in the student's kernel.
    text : str
        The first 200 characters of ``repr(value)``.

    Examples
    --------
    >>> from deadtime.grading.observe import Opaque, decode, encode
    >>> v = decode(encode(object()))
    >>> isinstance(v, Opaque), v.type_name
    (True, 'object')
    """

    type_name: str
    text: str = ""

    def __repr__(self) -> str:
        return f"<{self.type_name}: {self.text}>" if self.text else f"<{self.type_name}>"


def _float(x: float):
    if math.isfinite(x):
        return x
    return "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")


def _unfloat(x) -> float:
    if isinstance(x, str):
        if x in ("nan", "inf", "-inf"):
            return float(x)
        raise ValueError(f"not an observation: bad float {x!r}")
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise ValueError(f"not an observation: bad float {x!r}")
    return float(x)


class _Budget:
    def __init__(self) -> None:
        self.left = MAX_ELEMENTS

    def take(self, n: int) -> None:
        self.left -= n
        if self.left < 0:
            raise ValueError(f"the value holds more than {MAX_ELEMENTS:,} numbers, too many to grade")


def encode(value: Any) -> dict:
    """Encode ``value`` as tagged, JSON-serialisable data (see the module docstring).

    Booleans, integers, reals and complex numbers keep their kind (numpy
    scalars included); numeric numpy arrays keep their shape and kind;
    tuples, lists and dicts with string keys are encoded element by
    element; anything else becomes an :class:`Opaque` record.

    Parameters
    ----------
    value : object
        The student's answer.

    Returns
    -------
    dict
        ``{"t": <tag>, ...}``, ready for :func:`json.dumps`.

    Raises
    ------
    ValueError
        If the value holds more than :data:`MAX_ELEMENTS` numbers or is
        nested more than 32 levels deep.

    Examples
    --------
    >>> import numpy as np
    >>> from deadtime.grading.observe import encode
    >>> encode((1, 2.5, None))
    {'t': 'tuple', 'v': [{'t': 'int', 'v': 1}, {'t': 'float', 'v': 2.5}, {'t': 'none'}]}
    >>> encode(np.array([[1.0, np.nan]]))
    {'t': 'array', 'kind': 'f', 'shape': [1, 2], 'v': [1.0, 'nan']}
    """
    return _encode(value, _Budget(), 0)


def _encode(value: Any, budget: _Budget, depth: int) -> dict:
    if depth > _MAX_DEPTH:
        raise ValueError(f"the value is nested more than {_MAX_DEPTH} levels deep")
    if value is None:
        return {"t": "none"}
    if isinstance(value, (bool, np.bool_)):
        budget.take(1)
        return {"t": "bool", "v": bool(value)}
    if isinstance(value, numbers.Integral):
        budget.take(1)
        return {"t": "int", "v": int(value)}
    if isinstance(value, numbers.Real):
        budget.take(1)
        return {"t": "float", "v": _float(float(value))}
    if isinstance(value, numbers.Complex):
        budget.take(2)
        c = complex(value)
        return {"t": "complex", "v": [_float(c.real), _float(c.imag)]}
    if isinstance(value, str):
        return {"t": "str", "v": str(value)[:_MAX_STR]}
    if isinstance(value, np.ndarray):
        kind = value.dtype.kind
        if kind in "biufc":
            budget.take(int(value.size) * (2 if kind == "c" else 1))
            flat = np.asarray(value).ravel()
            if kind == "b":
                data = [bool(x) for x in flat]
            elif kind in "iu":
                data = [int(x) for x in flat]
            elif kind == "f":
                data = [_float(float(x)) for x in flat]
            else:
                data = [[_float(float(x.real)), _float(float(x.imag))] for x in flat]
            return {"t": "array", "kind": "i" if kind == "u" else kind, "shape": [int(n) for n in value.shape],
                    "v": data}
    if isinstance(value, (tuple, list)):
        budget.take(1)
        return {"t": "tuple" if isinstance(value, tuple) else "list",
                "v": [_encode(x, budget, depth + 1) for x in value]}
    if isinstance(value, dict) and all(isinstance(k, str) for k in value):
        budget.take(1)
        return {"t": "dict", "v": {str(k): _encode(v, budget, depth + 1) for k, v in value.items()}}
    try:
        text = repr(value)[:_MAX_REPR]
    except Exception:  # noqa: BLE001 - a broken __repr__ is the student's problem, not the grader's
        text = ""
    return {"t": "opaque", "type": type(value).__name__[:_MAX_REPR], "v": text}


def decode(data: Any) -> Any:
    """Turn :func:`encode`'s output back into Python values, checking every field.

    Tuples and lists come back as such, arrays as :class:`numpy.ndarray`
    (dtype bool, int64, float64 or complex128), numbers as ``bool``,
    ``int``, ``float`` or ``complex``, unknown objects as :class:`Opaque`.

    Parameters
    ----------
    data : object
        What :func:`json.loads` made of the kernel's observation.

    Returns
    -------
    object
        The value.

    Raises
    ------
    ValueError
        If ``data`` is not something :func:`encode` produces.

    Examples
    --------
    >>> import numpy as np
    >>> from deadtime.grading.observe import decode, encode
    >>> decode(encode((np.float64(0.5), np.arange(3), "d")))
    (0.5, array([0, 1, 2]), 'd')
    >>> decode({"t": "eval", "v": "__import__('os')"})
    Traceback (most recent call last):
        ...
    ValueError: not an observation: unknown tag 'eval'
    """
    return _decode(data, _Budget(), 0)


def _decode(data: Any, budget: _Budget, depth: int) -> Any:
    if depth > _MAX_DEPTH:
        raise ValueError("not an observation: nested too deep")
    if not isinstance(data, dict) or not isinstance(data.get("t"), str):
        raise ValueError(f"not an observation: {type(data).__name__} without a tag")
    tag, v = data["t"], data.get("v")
    if tag == "none":
        return None
    if tag == "bool":
        if not isinstance(v, bool):
            raise ValueError("not an observation: bad bool")
        return v
    if tag == "int":
        if isinstance(v, bool) or not isinstance(v, int):
            raise ValueError("not an observation: bad int")
        return v
    if tag == "float":
        return _unfloat(v)
    if tag == "complex":
        if not isinstance(v, list) or len(v) != 2:
            raise ValueError("not an observation: bad complex")
        return complex(_unfloat(v[0]), _unfloat(v[1]))
    if tag == "str":
        if not isinstance(v, str):
            raise ValueError("not an observation: bad str")
        return v
    if tag in ("tuple", "list"):
        if not isinstance(v, list):
            raise ValueError(f"not an observation: bad {tag}")
        budget.take(1)
        items = [_decode(x, budget, depth + 1) for x in v]
        return tuple(items) if tag == "tuple" else items
    if tag == "dict":
        if not isinstance(v, dict):
            raise ValueError("not an observation: bad dict")
        budget.take(1)
        return {str(k): _decode(x, budget, depth + 1) for k, x in v.items()}
    if tag == "array":
        kind, shape = data.get("kind"), data.get("shape")
        if (kind not in ("b", "i", "f", "c") or not isinstance(shape, list) or not isinstance(v, list)
                or not all(isinstance(n, int) and not isinstance(n, bool) and n >= 0 for n in shape)):
            raise ValueError("not an observation: bad array")
        size = math.prod(shape)
        if size != len(v):
            raise ValueError("not an observation: array size does not match its shape")
        budget.take(size * (2 if kind == "c" else 1))
        if kind == "b":
            if not all(isinstance(x, bool) for x in v):
                raise ValueError("not an observation: bad bool array")
            arr = np.array(v, dtype=bool)
        elif kind == "i":
            if not all(isinstance(x, int) and not isinstance(x, bool) for x in v):
                raise ValueError("not an observation: bad int array")
            try:
                arr = np.array(v, dtype=np.int64)
            except OverflowError:
                arr = np.array([float(x) for x in v])
        elif kind == "f":
            arr = np.array([_unfloat(x) for x in v], dtype=float)
        else:
            if not all(isinstance(x, list) and len(x) == 2 for x in v):
                raise ValueError("not an observation: bad complex array")
            arr = np.array([complex(_unfloat(x[0]), _unfloat(x[1])) for x in v], dtype=complex)
        return arr.reshape(shape)
    if tag == "opaque":
        name = data.get("type")
        if not isinstance(name, str) or not isinstance(v, str):
            raise ValueError("not an observation: bad opaque value")
        return Opaque(name[:_MAX_REPR], v[:_MAX_REPR])
    raise ValueError(f"not an observation: unknown tag {tag!r}")



def evaluate(expression: str, namespace: dict) -> Any:
    """Evaluate a check's observation expression without ``eval``: names, attributes, calls, indexing, literals.

    A check that needs a number derived from an object the student built
    writes it as an expression, e.g. ``"run(pid_er_cm(9)).u_applied"``.
    This walks the expression's syntax tree and allows only names looked up
    in ``namespace``, attribute access (no names starting with ``_``), calls
    with such arguments, indexing and slicing, numbers, strings, tuples and
    lists, and a leading minus. Anything else (operators, lambdas,
    comprehensions, ``__dunder__`` attributes) is refused, so no text is
    ever handed to Python's ``eval``.

    Parameters
    ----------
    expression : str
        The expression, written by the check.
    namespace : dict
        The notebook's globals.

    Returns
    -------
    object
        Its value.

    Raises
    ------
    ValueError
        For syntax that is not allowed.
    NameError
        For a name that is not in ``namespace``.

    Examples
    --------
    >>> import numpy as np
    >>> from deadtime.grading.observe import evaluate
    >>> int(evaluate("np.arange(5)[1:3].sum()", {"np": np}))
    3
    >>> evaluate("x.__class__", {"x": 1})
    Traceback (most recent call last):
        ...
    ValueError: not allowed in an observation: the attribute '__class__'
    """
    import ast

    tree = ast.parse(str(expression), mode="eval")

    def walk(node):
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float, complex, str, bool, type(None))):
            return node.value
        if isinstance(node, ast.Name):
            if node.id not in namespace:
                raise NameError(f"name {node.id!r} is not defined")
            return namespace[node.id]
        if isinstance(node, ast.Attribute):
            if node.attr.startswith("_"):
                raise ValueError(f"not allowed in an observation: the attribute {node.attr!r}")
            return getattr(walk(node.value), node.attr)
        if isinstance(node, ast.Call):
            if any(isinstance(a, ast.Starred) for a in node.args) or any(k.arg is None for k in node.keywords):
                raise ValueError("not allowed in an observation: *args or **kwargs")
            return walk(node.func)(*[walk(a) for a in node.args], **{k.arg: walk(k.value) for k in node.keywords})
        if isinstance(node, ast.Subscript):
            return walk(node.value)[walk(node.slice)]
        if isinstance(node, ast.Slice):
            return slice(*(None if part is None else walk(part) for part in (node.lower, node.upper, node.step)))
        if isinstance(node, (ast.Tuple, ast.List)):
            items = [walk(e) for e in node.elts]
            return tuple(items) if isinstance(node, ast.Tuple) else items
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            value = walk(node.operand)
            return -value if isinstance(node.op, ast.USub) else +value
        raise ValueError(f"not allowed in an observation: {type(node).__name__}")

    return walk(tree.body)
