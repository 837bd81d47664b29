"""Every public function, class and method documents every parameter (numpydoc).

The public objects are found, not listed: ``gyroctl.__all__`` plus the ``__all__`` of
every module of the package (``pkgutil``), so a new module or a new export is checked
as soon as it exists. Each object is run through :func:`numpydoc.validate.validate`,
keeping the codes in :data:`CHECKED`. Dataclass fields may be documented under
``Attributes`` instead of ``Parameters``: a dataclass's fields are both.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import pkgutil
import sys
from pathlib import Path

import numpydoc.validate
import pytest

import gyroctl

#: numpydoc codes that fail the test: no docstring, parameters missing from or
#: unknown to the Parameters section, a parameter without a type or a description.
CHECKED = {"GL08", "PR01", "PR02", "PR04", "PR07"}

# TEMPORARY allow-list: objects whose docstrings fail the check, in modules that were
# being written or edited by others when this test was added (so not fixed here).
# Fix the docstring, then delete the name: test_allow_list_is_current fails as soon
# as a listed object passes or disappears from an existing module, so the list can
# only shrink. Do not add names to it.
ALLOWED_FAILURES: set[str] = set()


def _module_names() -> list[str]:
    names = ["gyroctl"]
    for info in pkgutil.walk_packages(gyroctl.__path__, prefix="gyroctl."):
        if not any(part.startswith("_") for part in info.name.split(".")):
            names.append(info.name)
    return names


def _public_objects() -> dict[str, object]:
    """Qualified name (where defined) -> object, for every public function, class, method."""
    found: dict[str, object] = {}
    for modname in _module_names():
        module = importlib.import_module(modname)
        for name in getattr(module, "__all__", ()):
            obj = getattr(module, name)
            obj = getattr(obj, "python", obj)  # a numba kernel: its Python form's docstring
            if not (inspect.isclass(obj) or inspect.isfunction(obj)):
                continue  # constants are documented by ``#:`` comments
            if not obj.__module__.startswith("gyroctl"):
                continue
            found[f"{obj.__module__}.{obj.__qualname__}"] = obj
            if inspect.isclass(obj):
                for attr, member in vars(obj).items():
                    if attr.startswith("_"):
                        continue
                    if isinstance(member, (classmethod, staticmethod)):
                        member = getattr(obj, attr)
                    if inspect.isfunction(member) or inspect.ismethod(member):
                        found[f"{obj.__module__}.{obj.__qualname__}.{attr}"] = member
    return found


PUBLIC = _public_objects()


def _names(section) -> set[str]:
    return {n.strip() for names, _, _ in section for n in names.split(",")}


def docstring_errors(obj: object) -> list[tuple[str, str]]:
    """The numpydoc errors of ``obj`` whose codes are in :data:`CHECKED`."""
    if dataclasses.is_dataclass(obj) and (obj.__doc__ or "").startswith(f"{obj.__name__}("):
        return [("GL08", "The object does not have a docstring (only the dataclass default)")]
    doc = numpydoc.validate.get_doc_object(obj)
    errors = [(code, msg) for code, msg in numpydoc.validate.validate(doc)["errors"]
              if code in CHECKED]
    if dataclasses.is_dataclass(obj) and inspect.isclass(obj):
        fields = {f.name for f in dataclasses.fields(obj) if f.init}
        documented = _names(doc["Parameters"]) | _names(doc["Other Parameters"])
        documented |= _names(doc["Attributes"])
        missing = fields - documented
        errors = [e for e in errors if e[0] != "PR01"]
        if missing:
            errors.append(("PR01", f"Parameters {sorted(missing)} not documented"))
    return errors


def test_objects_found():
    # The walk must see the package's main entry points, or it checks nothing.
    for name in ("gyroctl.config.load_scenario", "gyroctl.plant.GyroParameters",
                 "gyroctl.controllers.adaptive.design_adaptive_gains"):
        assert name in PUBLIC


@pytest.mark.parametrize("qualname", sorted(set(PUBLIC) - ALLOWED_FAILURES))
def test_docstring_documents_every_parameter(qualname):
    errors = docstring_errors(PUBLIC[qualname])
    assert not errors, f"{qualname}: " + "; ".join(f"{c} {m}" for c, m in errors)


def _module_exists(qualname: str) -> bool:
    parts = qualname.split(".")
    return any(".".join(parts[:i]) in _MODULES for i in range(len(parts), 1, -1))


_MODULES = set(_module_names())


def test_allow_list_is_current():
    # A name whose module is not there (yet) is skipped: modules land one by one.
    fixed = {n for n in ALLOWED_FAILURES if n in PUBLIC and not docstring_errors(PUBLIC[n])}
    gone = {n for n in ALLOWED_FAILURES if n not in PUBLIC and _module_exists(n)}
    assert not fixed | gone, (f"remove from ALLOWED_FAILURES: fixed {sorted(fixed)}, "
                              f"gone {sorted(gone)}")


def test_every_config_key_is_documented():
    # The configuration reference (docs/configuration.rst) takes each key's
    # description from its settings class's docstring; the docs build fails on a
    # key without one, and so does this test, without Sphinx.
    ext = Path(__file__).resolve().parent.parent / "docs" / "_ext"
    if not ext.is_dir():
        pytest.skip("no docs/ in this tree")
    sys.path.insert(0, str(ext))
    try:
        schema = importlib.import_module("gyroctl_config_schema")
    finally:
        sys.path.remove(str(ext))
    sections, problems = schema.config_reference()
    assert not problems, "\n".join(problems)
    assert sum(len(rows) for rows in sections.values()) > 40  # found the keys
