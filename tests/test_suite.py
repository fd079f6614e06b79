"""Suite files: parsing, parameter grids, settings, roots and problems reported with their lines."""

import hashlib
import json
import re
from pathlib import Path

import pytest

import fusebench
from fusebench.bench.suite import (
    SuiteProblem,
    SuiteValidationError,
    config_label,
    load_suite,
    parse_suite,
    validate_suite,
)
from fusebench.errors import SuiteError

QUICKSTART = Path(__file__).resolve().parents[1] / "suites" / "quickstart.toml"


@pytest.fixture(autouse=True)
def plugins(scoped_registries):
    """Test plugins, forgotten after each test."""

    @fusebench.register_algorithm("t_suite_blend")
    def blend(sources, weight=0.5, offset=0.0):
        """Weighted blend plus an offset (test plugin)."""

    @fusebench.register_algorithm("t_suite_kernel", choices={"mode": ("a", "b")})
    def kernel(sources, sizes=(3, 5), mode="a"):
        """An algorithm with a sequence parameter (test plugin)."""

    @fusebench.register_metric(
        "t_suite_error",
        direction="lower",
        kind="reference",
        variants={"plain": {"scale": 1.0}, "double": {"scale": 2.0}},
    )
    def error(fused, reference, scale=1.0):
        """Scaled error (test plugin)."""

    @fusebench.register_metric("t_suite_contrast", direction="higher", kind="blind")
    def contrast(fused, sources, power=1.0):
        """Contrast (test plugin)."""

    @fusebench.register_dataset("t_suite_pairs", has_reference=True)
    def pairs(count=3, size=16, bits=8):
        """Random pairs (test plugin)."""

    @fusebench.register_dataset("t_suite_folder", has_reference=False)
    def folder(root="", pattern="*.png"):
        """Images from a folder (test plugin)."""


# Line numbers: 1 [suite], 2 name, 3 metrics, 5 [[datasets]], 8 and 11 [[algorithms]], 13 weight;
# text appended to it starts at line 14.
SUITE = """\
[suite]
name = "tiny"
metrics = ["t_suite_error", "t_suite_error:double", {name = "t_suite_contrast", power = 2}]

[[datasets]]
name = "t_suite_pairs"

[[algorithms]]
name = "t_suite_blend"

[[algorithms]]
name = "t_suite_blend"
weight = 0.8
"""


def write_suite(tmp_path, text, name="suite.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def with_settings(text, settings):
    """``text`` with extra ``[suite]`` lines after its name (line 3 onwards)."""
    return text.replace('name = "tiny"\n', f'name = "tiny"\n{settings}\n', 1)


TIMEOUT_MUST = "[suite] timeout must be a number of seconds > 0 and ≤ 1000000"


def problems_of(tmp_path, text, **options):
    return [(p.line, p.message) for p in validate_suite(write_suite(tmp_path, text), **options)]


def test_suite_file_is_parsed_into_configurations(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    suite = load_suite(write_suite(tmp_path, SUITE + 'label = "heavy"\n'))
    assert suite.name == "tiny" and suite.run_dir == Path("runs/tiny") and suite.output == "image"
    assert suite.timeout == 900.0 and suite.keep_fused == {"t_suite_blend", "heavy"}
    assert suite.source == str(tmp_path / "suite.toml")
    assert [(d.label, d.key) for d in suite.datasets] == [
        ("t_suite_pairs", "t_suite_pairs:default")
    ]
    assert [(a.label, dict(a.params)) for a in suite.algorithms] == [
        ("t_suite_blend", {}),
        ("heavy", {"weight": 0.8}),
    ]
    assert [(m.label, m.key, dict(m.params)) for m in suite.metrics] == [
        ("t_suite_error", "t_suite_error:plain", {}),
        ("t_suite_error:double", "t_suite_error:double", {}),
        ("t_suite_contrast", "t_suite_contrast:default", {"power": 2}),
    ]
    assert suite.algorithms[1].params_json == '{"weight":0.8}'


def test_settings_are_read_and_run_dir_can_be_overridden(tmp_path):
    text = with_settings(SUITE, 'run_dir = "out/here"\noutput = "raw"\ntimeout = 30')
    suite = load_suite(write_suite(tmp_path, text))
    assert suite.run_dir == Path("out/here") and suite.output == "raw"
    assert suite.timeout == 30.0 and isinstance(suite.timeout, float)
    assert (
        load_suite(write_suite(tmp_path, text), run_dir=tmp_path / "run").run_dir
        == tmp_path / "run"
    )


def test_labels_show_variant_and_non_default_parameters_only():
    suite = parse_suite(
        {
            "datasets": [{"name": "t_suite_pairs"}],
            "algorithms": [
                {"name": "t_suite_blend", "weight": 0.5},  # the default: not in the label
                {"name": "t_suite_blend", "offset": "1.5", "weight": 0.25},
            ],  # string coerced
            "metrics": [{"name": "t_suite_error", "variant": "double"}],
        },
        run_dir="elsewhere",
    )
    assert [a.label for a in suite.algorithms] == [
        "t_suite_blend",
        "t_suite_blend(offset=1.5,weight=0.25)",
    ]
    assert suite.algorithms[1].params == {"offset": 1.5, "weight": 0.25}
    assert suite.metrics[0].label == "t_suite_error:double"
    assert (
        suite.run_dir == Path("elsewhere") and suite.name == "suite" and suite.source == "<suite>"
    )


def test_the_quickstart_suite_is_valid():
    suite = load_suite(QUICKSTART)
    assert (
        suite.name == "quickstart"
        and suite.output == "image"
        and suite.run_dir == Path("runs/quickstart")
    )
    # an array for a sequence parameter (images) is one value, not a grid
    assert [(d.label, d.params["images"]) for d in suite.datasets[1:]] == [
        ("multifocus-halves", ("camera", "ascent")),
        ("multifocus-blobs", ("camera", "ascent")),
    ]
    assert len(suite.algorithms) == 8 and suite.keep_fused == {a.label for a in suite.algorithms}


# --- parameter grids ---------------------------------------------------------------------------


def test_a_grid_expands_in_table_order_with_sorted_default_labels():
    suite = parse_suite(
        {
            "datasets": ["t_suite_pairs"],
            "metrics": ["t_suite_error"],
            "algorithms": [
                {"name": "t_suite_blend", "weight": [0.25, 0.5], "offset": [1.5, 2.5, 3.5]}
            ],
        }
    )
    assert [(a.params.get("weight"), a.params.get("offset")) for a in suite.algorithms] == [
        (0.25, 1.5),
        (0.25, 2.5),
        (0.25, 3.5),
        (None, 1.5),
        (None, 2.5),
        (None, 3.5),
    ]
    assert [a.label for a in suite.algorithms] == [
        "t_suite_blend(offset=1.5,weight=0.25)",
        "t_suite_blend(offset=2.5,weight=0.25)",
        "t_suite_blend(offset=3.5,weight=0.25)",
        "t_suite_blend(offset=1.5)",
        "t_suite_blend(offset=2.5)",
        "t_suite_blend(offset=3.5)",
    ]


def test_config_label_writes_a_configuration_as_suite_labels_do():
    assert config_label("laplacian") == config_label("laplacian", {}) == "laplacian"
    assert config_label("dwt", {"wavelet": "db2", "levels": 3}) == "dwt(levels=3,wavelet=db2)"
    assert config_label("t", {"sizes": (3, 5), "flag": True}) == "t(flag=true,sizes=3-5)"


def test_a_labelled_grid_names_the_grid_parameters_only(tmp_path):
    grid = (
        '[[algorithms]]\nname = "laplacian"\n{label}levels = [3, 4]\n'
        'rule = ["max-abs", "consistency"]\n'
        'base_rule = "max-abs"\n'
    )
    text = (
        SUITE.split("[[algorithms]]")[0]
        + grid.format(label="")
        + "\n"
        + grid.format(label='label = "lap"\n')
    )
    suite = load_suite(write_suite(tmp_path, text))
    assert [a.label for a in suite.algorithms] == [
        "laplacian(base_rule=max-abs,levels=3)",
        "laplacian(base_rule=max-abs,levels=3,rule=consistency)",
        "laplacian(base_rule=max-abs)",
        "laplacian(base_rule=max-abs,rule=consistency)",
        "lap(levels=3,rule=max-abs)",
        "lap(levels=3,rule=consistency)",
        "lap(levels=4,rule=max-abs)",
        "lap(levels=4,rule=consistency)",
    ]
    assert [dict(a.params) for a in suite.algorithms[4:]] == [
        {"levels": 3, "base_rule": "max-abs"},
        {"levels": 3, "rule": "consistency", "base_rule": "max-abs"},
        {"base_rule": "max-abs"},
        {"rule": "consistency", "base_rule": "max-abs"},
    ]


def test_a_sequence_parameter_takes_an_array_of_arrays_as_its_grid():
    def algorithms(*entries):
        return parse_suite(
            {
                "datasets": ["t_suite_pairs"],
                "metrics": ["t_suite_error"],
                "algorithms": list(entries),
            }
        ).algorithms

    grid = algorithms({"name": "t_suite_kernel", "sizes": [[3, 5], [7, 9, 11]]})
    assert [(a.label, dict(a.params)) for a in grid] == [
        ("t_suite_kernel", {}),
        ("t_suite_kernel(sizes=7-9-11)", {"sizes": (7, 9, 11)}),
    ]
    [single] = algorithms({"name": "t_suite_kernel", "sizes": [7, 9]})
    assert (single.label, dict(single.params)) == ("t_suite_kernel(sizes=7-9)", {"sizes": (7, 9)})
    labelled = algorithms(
        {"name": "t_suite_kernel", "label": "k", "sizes": [[3, 5], [7]], "mode": ["a", "b"]}
    )
    assert [a.label for a in labelled] == [
        "k(mode=a,sizes=3-5)",
        "k(mode=b,sizes=3-5)",
        "k(mode=a,sizes=7)",
        "k(mode=b,sizes=7)",
    ]


def test_grid_mistakes_are_problems_on_their_lines(tmp_path):
    text = SUITE.replace(
        'name = "t_suite_pairs"\n', 'name = "t_suite_pairs"\nsize = [16, 32]\n'
    ) + (
        "offset = []\n"  # line 15
        "\n"
        "[[algorithms]]\n"  # line 17
        'name = "t_suite_kernel"\n'
        "sizes = [\n"
        "  [3, 5]\n"  # inside an array: not a header
        "]\n"
        'mode = ["a", "c"]\n'  # line 22
        "\n"
        "[[algorithms]]\n"  # line 24
        'name = "t_suite_blend"\n'
        "offset = [1.0, 1.0]\n"
    )
    assert problems_of(tmp_path, text) == [
        (
            7,
            "dataset #1 (t_suite_pairs): size: parameter grids (arrays of values) are only for "
            "[[algorithms]]",
        ),
        (15, "algorithm #2 (t_suite_blend): offset = [] is an empty grid (no value to try)"),
        (22, "algorithm #3 (t_suite_kernel): mode='c' is not one of 'a', 'b'"),
        (
            24,
            "algorithm #4 (t_suite_blend): 't_suite_blend(offset=1.0)' listed more than once; "
            'give the entries distinct labels (label = "...")',
        ),
    ]


# --- settings ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "setting, kept, candidates_kept",
    [
        ("", {"t_suite_blend", "t_suite_blend(weight=0.8)"}, True),
        ('keep_fused = "all"', {"t_suite_blend", "t_suite_blend(weight=0.8)"}, True),
        ('keep_fused = "none"', set(), False),
        ('keep_fused = ["t_suite_blend(weight=0.8)"]', {"t_suite_blend(weight=0.8)"}, False),
    ],
)
def test_keep_fused_resolves_to_labels(tmp_path, setting, kept, candidates_kept):
    suite = load_suite(write_suite(tmp_path, with_settings(SUITE, setting)))
    assert suite.keep_fused == kept
    assert {a.label for a in suite.algorithms if suite.keeps(a.label)} == kept
    # a sample's own candidate images are kept by "all" only
    assert suite.keeps("candidate-from-a-sample") is candidates_kept


@pytest.mark.parametrize(
    "setting, message",
    [
        (
            'keep_fused = ["t_suite_blend", "blend"]',
            "[suite] keep_fused names unknown algorithm label(s) 'blend'; "
            "labels: t_suite_blend, t_suite_blend(weight=0.8)",
        ),
        (
            'keep_fused = "some"',
            '[suite] keep_fused must be "all", "none" or a list of algorithm labels, got \'some\'',
        ),
        ("timeout = 0", f"{TIMEOUT_MUST}, got 0"),
        ("timeout = -1.5", f"{TIMEOUT_MUST}, got -1.5"),
        ('timeout = "10"', f"{TIMEOUT_MUST}, got '10'"),
        ("timeout = true", f"{TIMEOUT_MUST}, got True"),
        ("timeout = inf", f"{TIMEOUT_MUST}, got inf"),
        ("timeout = nan", f"{TIMEOUT_MUST}, got nan"),
        # finite, but past what the worker pool can wait for (it overflowed there)
        ("timeout = 1e300", f"{TIMEOUT_MUST}, got 1e+300"),
        ('output_mode = "raw"', 'output_mode was renamed output ("image" or "raw")'),
        (
            'output = "runs/x"',
            '[suite] output is now "image" or "raw" (what the metrics see), got \'runs/x\'; '
            "the run directory is run_dir",
        ),
        ("run_dir = 3", "[suite] run_dir must be a directory path, got 3"),
    ],
)
def test_bad_settings_are_problems_on_their_line(tmp_path, setting, message):
    assert problems_of(tmp_path, with_settings(SUITE, setting)) == [(3, message)]


def test_fractional_timeouts_are_kept(tmp_path):
    assert load_suite(write_suite(tmp_path, with_settings(SUITE, "timeout = 2.5"))).timeout == 2.5


# --- problems and their lines ------------------------------------------------------------------


def test_every_problem_is_reported_at_once_with_its_line(tmp_path):
    text = """\
[suite]
name = "lines"
output_mode = "raw"
metrics = ["t_suite_error",
           "t_suite_eror"]

[[datasets]]
name = "t_suite_pairs"

[[algorithms]]
name = "t_suite_blend"
weight = 0.25
offset = "much"

[[algorithms]]
name = "t_suite_blnd"
"""
    path = write_suite(tmp_path, text)
    expected = [
        (3, "output_mode was renamed output"),
        (
            5,
            "metric #2 (t_suite_eror): unknown metric 't_suite_eror'; did you mean t_suite_error? ",
        ),
        (13, "algorithm #1 (t_suite_blend): offset='much' is not a finite number"),
        (
            15,
            "algorithm #2 (t_suite_blnd): unknown algorithm 't_suite_blnd'; did you mean "
            "t_suite_blend? ",
        ),
    ]
    problems = validate_suite(path)
    assert [p.line for p in problems] == [line for line, _ in expected]
    assert all(fragment in p.message for p, (_, fragment) in zip(problems, expected))
    with pytest.raises(SuiteValidationError) as raised:
        load_suite(path)
    assert raised.value.problems == problems
    message = str(raised.value)
    assert message.startswith(f"{path}: 4 problems: {path}:3: output_mode was renamed output")
    assert [int(n) for n in re.findall(rf"{re.escape(str(path))}:(\d+): ", message)] == [
        3,
        5,
        13,
        15,
    ]
    assert "\n" not in message


@pytest.mark.parametrize(
    "text, line, pattern",
    [
        (
            SUITE.replace('name = "t_suite_blend"\n\n', 'name = "t_suite_blnd"\n\n', 1),
            8,
            r"^algorithm #1 \(t_suite_blnd\): unknown algorithm 't_suite_blnd'; did you mean "
            r"t_suite_blend\? valid: .*t_suite_blend",
        ),
        (
            SUITE + "wieght = 0.3\n",
            14,
            r"^algorithm #2 \(t_suite_blend\): unknown parameter\(s\) wieght; "
            r"valid: offset, weight$",
        ),
        (SUITE + 'offset = "heavy"\n', 14, r"offset='heavy' is not a finite number"),
        (
            SUITE.replace("t_suite_error:double", "t_suite_error:triple"),
            3,
            r"^metric #2 \(t_suite_error:triple\): "
            r"unknown variant 'triple' of metric 't_suite_error'; valid: double, plain$",
        ),
        (
            SUITE.replace('name = "t_suite_pairs"', 'name = "t_suite_pears"'),
            5,
            r"unknown dataset 't_suite_pears'",
        ),
        (
            SUITE.replace('name = "t_suite_pairs"', 'name = "t_suite_pairs"\ncolour = true'),
            7,
            r"^dataset #1 .*unknown parameter\(s\) colour; valid: bits, count, size$",
        ),
        (
            SUITE.replace("weight = 0.8\n", ""),
            11,
            r"'t_suite_blend' listed more than once; give the entries distinct labels",
        ),
        (
            SUITE.replace('"t_suite_error:double"', '"t_suite_error"'),
            3,
            r"^metric #2 \(t_suite_error\): 't_suite_error' listed more than once; "
            r"list each metric variant once",
        ),
        (
            SUITE + '\n[[algorithm]]\nname = "t_suite_blend"\n',
            15,
            r"^unknown key algorithm at the top level",
        ),
        (
            with_settings(SUITE, 'ouput = "x"'),
            3,
            r"^unknown key ouput in \[suite\]; valid: name, run_dir, output",
        ),
        (
            SUITE.replace('name = "tiny"', 'name = "../tiny"'),
            2,
            r"^\[suite\] name must be a plain name",
        ),
        (
            SUITE + 'metrics = ["t_suite_error"]\n',
            14,
            r"^algorithm #2 \(t_suite_blend\): metrics belong in \[suite\]",
        ),
        (SUITE.replace("metrics = [", "metric = ["), 3, r"^unknown key metric in \[suite\]"),
        (
            SUITE.replace("power = 2", 'label = ""'),
            3,
            r"^metric #3 \(t_suite_contrast\): label must be a non-empty string",
        ),
        (
            SUITE.replace('"t_suite_error", "t_suite_error:double", ', ""),
            None,
            None,
        ),  # the control: valid
        (
            "[suite]\nname = 'x'\nmetrics = ['t_suite_error']\n",
            None,
            r"^no \[\[datasets\]\] listed$",
        ),
    ],
)
def test_each_mistake_is_a_problem_naming_the_file_and_line(tmp_path, text, line, pattern):
    path = write_suite(tmp_path, text, "broken-suite.toml")
    if pattern is None:
        load_suite(path)
        return
    with pytest.raises(SuiteValidationError) as raised:
        load_suite(path)
    assert any(p.line == line and re.search(pattern, p.message) for p in raised.value.problems), (
        raised.value.problems
    )
    assert isinstance(raised.value, SuiteError) and str(raised.value).startswith(f"{path}: ")


def test_a_toml_syntax_error_is_one_problem_on_its_line(tmp_path):
    path = write_suite(tmp_path, '[suite]\nname = "x"\n\n[[datasets]\nname = "bars"\n')
    [problem] = validate_suite(path)
    assert problem.line == 4
    # the position moves from tomllib's text to the problem's line
    assert problem.message.startswith("invalid TOML: Expected ']]'")
    assert problem.message.endswith("(column 11)")
    assert "line" not in problem.message


def test_a_missing_suite_file_is_one_problem_without_a_line(tmp_path):
    path = tmp_path / "nothing.toml"
    assert validate_suite(path) == [SuiteProblem(None, "no such suite file")]
    with pytest.raises(SuiteValidationError) as raised:
        load_suite(path)
    assert str(raised.value) == f"{path}: 1 problem: {path}: no such suite file"


def test_a_valid_suite_has_no_problems(tmp_path):
    assert validate_suite(write_suite(tmp_path, SUITE)) == []


# --- dataset roots -----------------------------------------------------------------------------

FOLDER_SUITE = SUITE.replace(
    "[[algorithms]]", '[[datasets]]\nname = "t_suite_folder"\nroot = "data"\n\n[[algorithms]]', 1
)  # root on line 10


def test_a_relative_root_is_relative_to_the_current_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "data").mkdir()
    suite = load_suite(write_suite(tmp_path, FOLDER_SUITE))
    # kept absolute, so that a report or worker run from elsewhere reads the same folder
    assert suite.datasets[1].params == {"root": str(tmp_path / "data")}
    (tmp_path / "data").rmdir()
    assert problems_of(tmp_path, FOLDER_SUITE) == [
        (10, "dataset #2 (t_suite_folder): root folder 'data' does not exist")
    ]
    (tmp_path / "data").write_text("not a folder")
    assert problems_of(tmp_path, FOLDER_SUITE) == [
        (10, "dataset #2 (t_suite_folder): root 'data' is not a folder")
    ]


def test_root_overrides_every_dataset_root(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    other = tmp_path / "other"
    other.mkdir()
    text = FOLDER_SUITE + '\n[[datasets]]\nname = "t_suite_folder"\nlabel = "second"\n'
    suite = load_suite(write_suite(tmp_path, text), root=other)
    assert [d.params.get("root") for d in suite.datasets] == [None, str(other), str(other)]
    # an overridden root that does not exist is reported on each dataset's header line
    assert problems_of(tmp_path, text, root="gone") == [
        (8, "dataset #2 (t_suite_folder): root folder 'gone' does not exist"),
        (19, "dataset #3 (t_suite_folder): root folder 'gone' does not exist"),
    ]


def test_root_needs_a_dataset_that_takes_one(tmp_path):
    assert problems_of(tmp_path, SUITE, root=tmp_path) == [
        (None, "--root given, but no dataset of the suite takes a root")
    ]


def test_a_dataset_root_left_empty_is_a_problem(tmp_path):
    text = FOLDER_SUITE.replace('root = "data"\n', "")
    assert problems_of(tmp_path, text) == [
        (8, 'dataset #2 (t_suite_folder): no root folder given (root = "..." or --root)')
    ]


# --- content hash ------------------------------------------------------------------------------


def test_content_hash_follows_the_file_bytes(tmp_path):
    path = write_suite(tmp_path, SUITE)
    first = load_suite(path)
    assert first.content_hash == hashlib.sha256(SUITE.encode()).hexdigest()
    assert load_suite(path).content_hash == first.content_hash
    path.write_text(SUITE + "# a comment changes the bytes, not the configurations\n")
    second = load_suite(path)
    assert second.content_hash != first.content_hash and second.algorithms == first.algorithms


def test_content_hash_of_a_document_is_that_of_its_sorted_json():
    document = {"metrics": ["t_suite_error"], "datasets": [{"name": "t_suite_pairs", "size": 8}]}
    expected = hashlib.sha256(
        json.dumps(document, sort_keys=True, default=str).encode()
    ).hexdigest()
    assert parse_suite(document).content_hash == expected
    document["datasets"][0]["size"] = 9
    assert parse_suite(document).content_hash != expected
