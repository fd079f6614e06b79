"""Names that moved (issue 15's layout) still import from their old modules, with a warning."""

import importlib

import pytest

MOVED = [
    ("fusebench.registration", "fusebench.applications.registration", "warp"),
    ("fusebench.registration", "fusebench.applications.registration", "register"),
    ("fusebench.algorithms.cwd", "fusebench.applications.cwd", "fcm_memberships"),
    ("fusebench.algorithms.cwd", "fusebench.applications.cwd", "optimal_partition"),
    ("fusebench.algorithms.enhancement", "fusebench.applications.enhancement", "aindane_z"),
    ("fusebench.algorithms.enhancement", "fusebench.applications.enhancement", "enhanced_visible"),
    ("fusebench.reports.robustness", "fusebench.studies.robustness", "misregister"),
    ("fusebench.reports.robustness", "fusebench.studies.robustness", "default_margin"),
    ("fusebench.reports.validation", "fusebench.studies.subjective", "validate_metrics"),
    ("fusebench.reports", "fusebench.studies.subjective", "Validation"),
    ("fusebench.reports.cwd_tables", "fusebench.studies.cwd", "cwd_tables"),
    ("fusebench.reports.cwd_tables", "fusebench.studies.cwd", "SCORE_COLUMNS"),
    ("fusebench.reports.figures", "fusebench.reports.registration", "registration_figure"),
]


@pytest.mark.parametrize(("old", "new", "name"), MOVED)
def test_a_moved_name_is_the_new_one_with_a_deprecation_warning(old, new, name):
    with pytest.warns(DeprecationWarning, match=f"{old}.{name} has moved to {new}.{name}"):
        value = getattr(importlib.import_module(old), name)
    assert value is getattr(importlib.import_module(new), name)


def test_names_that_never_existed_are_still_missing():
    module = importlib.import_module("fusebench.algorithms.cwd")
    with pytest.raises(AttributeError):
        module.no_such_function  # noqa: B018
    # the registered algorithm itself did not move
    from fusebench.registry import ALGORITHMS

    assert ALGORITHMS.get("cwd").func is module.cwd


def test_validate_metrics_is_the_subjective_study_under_its_old_name(tmp_path):
    from fusebench.studies.subjective import validate_metrics

    params = {"images": ("camera",), "size": 32, "types": ("gaussian_blur",)}
    with pytest.warns(
        DeprecationWarning, match="now fusebench.studies.subjective.subjective_study"
    ):
        study = validate_metrics(
            "graded_distortions",
            ["rmse"],
            params=params,
            run_dir=tmp_path / "run",
            workers=1,
            n_bootstrap=0,
            progress=False,
        )
    assert study.samples == 5 and list(study.evaluations) == ["rmse"]
