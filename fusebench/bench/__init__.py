"""Benchmark suites: the TOML suite format and the runner that fuses, scores and writes results."""

from .runner import RESULT_COLUMNS, run_suite, safe_path_component, write_results
from .suite import PluginConfig, Suite, load_suite, parse_suite

__all__ = ["RESULT_COLUMNS", "PluginConfig", "Suite", "load_suite", "parse_suite", "run_suite",
           "safe_path_component", "write_results"]
