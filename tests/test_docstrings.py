"""Every public callable of deadtime documents what it computes, all its parameters, and shows an example.

In the spirit of python-control's docstring test: the public API is every
name in the ``__all__`` of a ``deadtime`` module, and every public method of
the public classes defined there. For each, the numpydoc sections are parsed
(numpydoc's own parser) and the test fails when

* the docstring is missing or its summary line is empty;
* a parameter of the signature is not described under "Parameters" (or
  "Other Parameters"); a class documents its constructor's parameters;
* a module-level function or class has no "Examples" section with a
  doctest (``>>>``), which ``pytest --doctest-modules`` then runs.

Properties and attributes are not callables; inherited methods are checked
where they are defined.
"""

import importlib
import inspect
import pkgutil
import warnings

import pytest
from numpydoc.docscrape import ClassDoc, FunctionDoc

import deadtime

MODULES = sorted(
    name for _, name, _ in pkgutil.walk_packages(deadtime.__path__, "deadtime.")
    if not name.endswith("__main__")
)


def _public_objects():
    """(qualified name, object, is_method) of the public API, each once."""
    seen, out = set(), []
    for modname in MODULES:
        mod = importlib.import_module(modname)
        for name in getattr(mod, "__all__", ()):
            obj = getattr(mod, name)
            if not (inspect.isfunction(obj) or inspect.isclass(obj)) or obj.__module__ != modname:
                continue
            if id(obj) in seen:
                continue
            seen.add(id(obj))
            out.append((f"{modname}.{name}", obj, False))
            if inspect.isclass(obj):
                for attr, member in vars(obj).items():
                    if attr.startswith("_") or not (inspect.isfunction(member) or isinstance(member, classmethod)):
                        continue
                    func = member.__func__ if isinstance(member, classmethod) else member
                    out.append((f"{modname}.{name}.{attr}", func, True))
    return out


PUBLIC = _public_objects()


def _documented_params(doc):
    names = set()
    for section in ("Parameters", "Other Parameters"):
        for p in doc[section]:
            for part in p.name.split(","):
                names.add(part.strip().lstrip("*"))
    return names


def _signature_params(obj):
    target = obj.__init__ if inspect.isclass(obj) else obj
    if inspect.isclass(obj) and target is object.__init__:
        return []
    try:
        sig = inspect.signature(target)
    except (TypeError, ValueError):
        return []
    return [p.name for p in sig.parameters.values() if p.name not in ("self", "cls")]


def _parse(obj):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")          # numpydoc warns about sections it does not know
        return ClassDoc(obj) if inspect.isclass(obj) else FunctionDoc(obj)


@pytest.mark.parametrize("qualname, obj, is_method", PUBLIC, ids=[q for q, _, _ in PUBLIC])
def test_docstring_documents_every_parameter(qualname, obj, is_method):
    assert obj.__doc__ and obj.__doc__.strip(), f"{qualname} has no docstring"
    doc = _parse(obj)
    assert "".join(doc["Summary"]).strip(), f"{qualname}: the docstring has no summary line"
    missing = [p for p in _signature_params(obj) if p not in _documented_params(doc)]
    assert not missing, f"{qualname}: parameters not documented under 'Parameters': {missing}"


@pytest.mark.parametrize("qualname, obj", [(q, o) for q, o, m in PUBLIC if not m], ids=[q for q, _, m in PUBLIC if not m])
def test_public_function_or_class_shows_an_example(qualname, obj):
    examples = "\n".join(_parse(obj)["Examples"])
    assert ">>>" in examples, f"{qualname} has no 'Examples' section with a doctest"


@pytest.mark.parametrize("qualname, obj", [(q, o) for q, o, _ in PUBLIC], ids=[q for q, _, _ in PUBLIC])
def test_no_private_parameter_in_a_public_signature(qualname, obj):
    private = [p for p in _signature_params(obj) if p.startswith("_")]
    assert not private, f"{qualname} has private parameters in its public signature: {private}"
