"""Benchmark suites: the TOML suite format, the resumable runner, its store and exports."""

from .export import EXPORT_FORMATS, export_results, load_results, run_info
from .plan import safe_path_component
from .runner import RunSummary, run_suite, write_results
from .store import RESULT_COLUMNS, ResultStore
from .suite import load_suite, parse_suite
from .suite_config import PluginConfig, Suite

__all__ = [
    "EXPORT_FORMATS",
    "RESULT_COLUMNS",
    "PluginConfig",
    "ResultStore",
    "RunSummary",
    "Suite",
    "export_results",
    "load_results",
    "load_suite",
    "parse_suite",
    "run_info",
    "run_suite",
    "safe_path_component",
    "write_results",
]
