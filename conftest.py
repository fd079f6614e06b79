"""Doctests of the package, README.md and docs/*.md: their examples get ``tmp``, a fresh folder,
so that they write nothing into the checkout."""

import pytest
from _pytest.doctest import DoctestItem


@pytest.fixture(autouse=True)
def _doctest_folder(request, doctest_namespace, tmp_path_factory):
    if isinstance(request.node, DoctestItem):
        doctest_namespace["tmp"] = tmp_path_factory.mktemp("doctest")
