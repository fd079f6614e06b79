"""Shared fixtures."""

from pathlib import Path

import pytest

SHARED_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"
# plugin files that suites import by path: collecting them for doctests would register their
# plugins a second time, under another module
collect_ignore = ["plugins"]


@pytest.fixture(scope="session")
def shared_data():
    """The real datasets kept beside the project (../shared/data); skip when absent."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"real datasets not present at {SHARED_DATA}")
    return SHARED_DATA


@pytest.fixture
def cli(capsys):
    """Run the command line in-process: ``cli(*argv)`` → (exit code, stdout, stderr)."""
    from fusebench import cli as command_line

    def run(*argv):
        code = command_line.main([str(arg) for arg in argv])
        captured = capsys.readouterr()
        return code, captured.out, captured.err

    return run


@pytest.fixture
def scoped_registries():
    """Plugins a test registers are forgotten after it (the built-ins stay)."""
    from fusebench.registry import ALGORITHMS, DATASETS, METRICS

    with ALGORITHMS.scoped(), DATASETS.scoped(), METRICS.scoped():
        yield
