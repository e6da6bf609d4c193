"""The radius module's list of array functions is the one list the regulator and the package re-export.

``radius.ARRAY_FUNCTIONS`` is read by ``regulator.__all__``; what it must hold is decided here from
the functions themselves (their signatures, ``inspect``), not from the list: every public function
``radius.py`` defines that takes an array ``t`` and the ``gains`` (the scalar kernels take floats and
``ln_floor_sq`` takes the gains alone). A name dropped from the list, or a new array function left
out of it, would leave it unexported.
"""

from __future__ import annotations

import inspect
import pickle

import orchestrate.controllers as controllers
from orchestrate.controllers.dixon import radius, regulator


def _defined_functions() -> dict[str, object]:
    return {n: f for n, f in vars(radius).items()
            if inspect.isfunction(f) and f.__module__ == radius.__name__ and not n.startswith("_")}


def test_the_list_is_the_functions_of_t_and_gains():
    taking = {n for n, f in _defined_functions().items() if {"t", "gains"} <= set(inspect.signature(f).parameters)}
    assert len(radius.ARRAY_FUNCTIONS) == len(set(radius.ARRAY_FUNCTIONS))
    assert set(radius.ARRAY_FUNCTIONS) == taking
    assert "radius_terms" not in taking and "ln_floor_sq" not in taking   # kernels: floats; the gains alone


def test_radius_exports_every_function_it_defines():
    assert set(_defined_functions()) <= set(radius.__all__)


def test_the_regulator_and_the_package_re_export_the_same_objects():
    for name in radius.ARRAY_FUNCTIONS:
        assert name in regulator.__all__ and getattr(regulator, name) is getattr(radius, name)
        assert name in controllers.__all__ and getattr(controllers, name) is getattr(radius, name)


def test_each_array_function_is_named_as_exported_and_pickles_by_reference():
    """The four of (17) are made by one helper (``_radius_function``): each must carry the name it is exported
    under, so ``help()`` and tracebacks name it and ``pickle`` (process executors) finds it again."""
    for name in radius.ARRAY_FUNCTIONS:
        func = getattr(radius, name)
        assert (func.__name__, func.__qualname__, func.__module__) == (name, name, radius.__name__)
        assert pickle.loads(pickle.dumps(func)) is func
