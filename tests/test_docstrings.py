"""The usage examples in the public API's docstrings run (those that simulate are marked
+SKIP: the examples and their tests run those)."""

import doctest
import importlib

import pytest

import tcpa

MODULES = ["tcpa", "tcpa.config.root", "tcpa.simulation", "tcpa.results.result", "tcpa.studies"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples_run(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, extraglobs={"tcpa": tcpa}, optionflags=doctest.ELLIPSIS)
    assert result.failed == 0


def test_every_public_name_is_documented_with_an_example_or_units():
    for name in tcpa.__all__:
        if name == "__version__":
            continue
        doc = getattr(tcpa, name).__doc__ or ""
        assert len(doc) > 40, name
    for name in ("simulate", "load", "study"):
        assert "Example" in getattr(tcpa, name).__doc__, name
    for method in ("default", "from_toml", "to_toml", "replace"):
        assert "Example" in getattr(tcpa.Config, method).__doc__, method
