"""A fixed suite exports bit-identical values before and after the code moves (issue 15).

``data/layout_export.csv`` was exported by fusebench as it was before the move into
``applications/``, ``studies/`` and ``cli/`` (commit f607d25: ``fusebench run
tests/data/layout_suite.toml`` then ``fusebench export -f csv``), its timing columns dropped.
"""

from pathlib import Path

import pandas as pd

DATA = Path(__file__).parent / "data"
COLUMNS = ["dataset", "sample", "algorithm", "params", "metric", "variant", "value", "status"]


def test_the_fixed_suite_exports_the_values_it_exported_before_the_move(tmp_path, cli):
    run_dir = tmp_path / "run"
    code, _, err = cli("run", DATA / "layout_suite.toml", "--run-dir", run_dir, "-j", 1, "-q")
    assert code == 0, err
    assert cli("export", run_dir, "-f", "csv", "-o", tmp_path / "now.csv")[0] == 0
    now = pd.read_csv(tmp_path / "now.csv", keep_default_na=False)[COLUMNS]
    before = pd.read_csv(DATA / "layout_export.csv", keep_default_na=False)
    assert len(before) == 120
    # read back from full-precision CSV, equal floats are equal bit for bit
    pd.testing.assert_frame_equal(now, before, check_exact=True)
