"""The examples in the docstrings run and print what they show.

They are run on the installed package (so this works for an editable and a
regular install alike).
"""

from __future__ import annotations

import doctest
import importlib
import pkgutil
import warnings

import pytest

import tiso

MODULES = sorted(
    m.name
    for m in pkgutil.walk_packages(tiso.__path__, prefix="tiso.")
    if m.name != "tiso.__main__"
)


@pytest.mark.parametrize("name", ["tiso", *MODULES])
def test_docstring_examples(name):
    module = importlib.import_module(name)
    flags = doctest.NORMALIZE_WHITESPACE | doctest.ELLIPSIS
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", tiso.ReactionsNotUniqueWarning)
        result = doctest.testmod(
            module, optionflags=flags, extraglobs={"np": __import__("numpy")}
        )
    assert result.failed == 0


def test_there_are_docstring_examples():
    finder = doctest.DocTestFinder()
    count = sum(
        len(t.examples)
        for name in MODULES
        for t in finder.find(importlib.import_module(name))
    )
    assert count >= 15
