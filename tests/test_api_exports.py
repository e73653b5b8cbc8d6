"""The public names a notebook user reaches: every name in a package's ``__all__`` resolves."""

from __future__ import annotations

import importlib

import pytest

import dmpmanifold

# the library packages (app needs the app extra, cli and study are not imported by name)
PACKAGES = ["dmpmanifold", "dmpmanifold.dmp", "dmpmanifold.core", "dmpmanifold.analysis"]


def test_star_import_of_the_package_works():
    # a stale entry of the lazy exports (save_analysis pointed at the module it moved out of)
    # made ``from dmpmanifold import *`` fail with AttributeError
    namespace: dict = {}
    exec("from dmpmanifold import *", namespace)
    assert callable(namespace["save_analysis"])
    assert namespace["save_analysis"] is importlib.import_module("dmpmanifold.analysis").save_analysis


@pytest.mark.parametrize("package", PACKAGES)
def test_every_name_in_all_resolves(package):
    mod = importlib.import_module(package)
    missing = []
    for name in mod.__all__:
        try:
            getattr(mod, name)
        except AttributeError:
            missing.append(name)
    assert not missing, (package, missing)


def test_lazy_exports_name_the_module_that_defines_each_name():
    wrong = [name for name, module in dmpmanifold._EXPORTS.items()
             if name not in vars(importlib.import_module(module))]
    assert not wrong
