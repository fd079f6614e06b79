"""Numbers are checked before they are used: declared ranges, non-finite values, huge integers.

One rule, :meth:`fusebench.registry.Plugin.bind`, serves the API, ``--param`` and suites, so
``fusebench validate`` rejects exactly what ``fusebench run`` rejects while loading.
"""

import math

import numpy as np
import pytest

import fusebench
from fusebench.errors import ParameterError, RegistrationError
from fusebench.ranges import MAX_DIGITS, TIMEOUT, Range, check_timeout, shown
from fusebench.registry import ALGORITHMS, DATASETS, METRICS

# --- the rule --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "bounds, integer, text",
    [
        (Range(1, 16), True, "an integer from 1 to 16"),
        (Range(0, 1), False, "a number from 0 to 1"),
        (Range(0, 1, open_low=True), False, "a number > 0 and ≤ 1"),
        (Range(0, math.inf, open_low=True), False, "a number > 0"),
        (Range(), False, "a finite number"),
        (Range(nonfinite=True), False, "a number"),
        (Range(), True, "an integer from -9223372036854775808 to 9223372036854775807"),
    ],
)
def test_a_range_describes_itself(bounds, integer, text):
    assert bounds.describe(integer=integer) == text


def test_a_range_parses_only_what_it_allows():
    levels = Range(1, 16)
    assert levels.parse(" 4 ", integer=True) == 4 and levels.parse(4, integer=True) == 4
    for bad in ("0", "17", "2.0", 2.0, True, "x", "9" * 5000, 10**5000, -(10**400)):
        assert levels.parse(bad, integer=True) is None, bad
    unit = Range(0, 1)
    assert unit.parse("0.5") == 0.5 and type(unit.parse(1)) is int  # an int stays an int
    for bad in ("nan", math.nan, math.inf, "1e400", "-0.1", "1" * (MAX_DIGITS + 1)):
        assert unit.parse(bad) is None, bad
    assert Range(nonfinite=True).parse("nan") is not None
    assert Range(0, 1).parse("0.5", text=False) is None  # a suite's timeout is no text


def test_huge_integers_are_shown_by_their_size():
    assert shown(10**5000) == "an integer of about 5001 digits"
    assert shown(99999999999999999999999) == "99999999999999999999999"
    assert shown("x" * 100).endswith("…") and len(shown("x" * 100)) == 40


def test_timeouts_are_finite_positive_and_waitable():
    assert check_timeout(900) == 900.0 and check_timeout(TIMEOUT.high) == 1e6
    for bad in (0, -1, math.inf, math.nan, 1e10, 1e300, True, "10"):
        with pytest.raises(ParameterError, match=r"^timeout must be a number of seconds > 0 and"):
            check_timeout(bad)


# --- declared at registration ----------------------------------------------------------------


def test_a_range_is_checked_where_it_is_declared(scoped_registries):
    def blend(sources, weight=0.5, levels=3, name="x"):
        """Test plugin."""

    cases = [
        ({"wieght": (0, 1)}, r"ranges for unknown parameter\(s\) wieght"),
        ({"name": (0, 1)}, "a range for name, whose default 'x' is no number"),
        ({"weight": (0, 0.25)}, r"weight=0.5 is not a number from 0 to 0.25 \(the default"),
        ({"levels": (2, 1)}, "a range needs low ≤ high"),
        ({"levels": "1-3"}, "the range of levels must be"),
    ]
    for ranges, message in cases:
        with pytest.raises(RegistrationError, match=message):
            fusebench.register_algorithm("t_ranges_bad", ranges=ranges)(blend)
    # a pinned value must lie in the range as well
    with pytest.raises(RegistrationError, match="levels=9 is not an integer from 1 to 4"):
        fusebench.register_algorithm(
            "t_ranges_pin", variants={"deep": {"levels": 9}}, ranges={"levels": (1, 4)}
        )(blend)


def test_undeclared_numbers_are_finite_unless_their_default_is_not(scoped_registries):
    @fusebench.register_metric("t_ranges_cut", kind="fused", direction="higher")
    def cut(fused, low=0.0, high=math.inf, steps=(1, 2)):
        """Test plugin."""

    plugin = METRICS.get("t_ranges_cut")
    assert plugin.bind({"high": "inf"})["high"] == math.inf  # its default says it takes inf
    with pytest.raises(ParameterError, match="low='nan' is not a finite number"):
        plugin.bind({"low": "nan"})
    assert plugin.bind({"steps": "3, 4"})["steps"] == (3, 4)
    assert plugin.bind({"steps": 5})["steps"] == (5,)  # one number is a list of one
    with pytest.raises(ParameterError, match=r"steps=\(3, 4.5\): 4.5 is not an integer"):
        plugin.bind({"steps": (3, 4.5)})


def test_a_check_sees_the_parameters_together_and_not_in_part(scoped_registries):
    def ring(params):
        if not params["inner"] < params["outer"]:
            raise ParameterError("t_ranges_ring: need inner < outer")

    @fusebench.register_dataset("t_ranges_ring", has_reference=False, check=ring)
    def rings(inner=1, outer=2):
        """Test plugin."""
        return []

    plugin = DATASETS.get("t_ranges_ring")
    assert plugin.bind({"inner": 5}, partial=True)["inner"] == 5
    # the plugin's own name, which its message repeats, is said once
    with pytest.raises(
        ParameterError, match=r"^dataset t_ranges_ring:default: need inner < outer$"
    ):
        plugin.bind({"inner": 5})
    assert fusebench.load_dataset("t_ranges_ring", inner=5, outer=6) == []


def test_every_builtin_numeric_parameter_has_a_declared_range():
    # registration has checked every default against it; the listing shows it
    declared = {
        plugin.key: {name: plugin.param_range(name) for name in plugin.numbers}
        for registry in (ALGORITHMS, METRICS, DATASETS)
        for plugin in registry
    }
    assert declared["laplacian:default"] == {"levels": "[1, 16]"}
    assert declared["histeq:default"]["nbins"] == "[2, 1048576]"
    assert declared["pblind_prime:default"]["threshold"] == "[0, 1]"
    assert declared["bars:default"] == {
        "size": "[8, 4096]",
        "noise": "[0, 1000]",
        "seed": "[0, 4294967295]",
    }
    undeclared = [
        f"{plugin.key} {name}"
        for registry in (ALGORITHMS, METRICS, DATASETS)
        for plugin in registry
        for name in plugin.numbers
        if plugin.func.__module__.startswith("fusebench.")  # not other tests' plugins
        and name in plugin.params
        and plugin.param_range(name) is None
    ]
    assert undeclared == []


# --- the API and the command line -------------------------------------------------------------


def test_the_api_refuses_before_computing():
    image = np.zeros((64, 64))
    for levels in (20000, 99999999999999999999999, 10**5000):
        with pytest.raises(ParameterError, match="levels=.* is not an integer from 1 to 16"):
            fusebench.fuse([image, image], "laplacian", levels=levels)
    with pytest.raises(ParameterError, match="threshold=nan is not a number from 0 to 1"):
        fusebench.score("pblind_prime", image, sources=[image, image], threshold=math.nan)
    with pytest.raises(ParameterError, match="nbins=0 is not an integer from 2 to 1048576"):
        fusebench.fuse([image, image], "histeq", nbins=0)
    with pytest.raises(ParameterError, match="size=4 is not an integer from 8 to 4096"):
        fusebench.load_dataset("bars", size=4)


def test_the_command_line_refuses_in_one_line(cli, tmp_path):
    source = tmp_path / "a.png"
    fusebench.write_image(source, np.zeros((16, 16)))
    code, _, err = cli(
        "fuse", source, source, "-a", "laplacian", "-p", "levels=20000", "-o", "f.png"
    )
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err
    assert "levels='20000' is not an integer from 1 to 16" in err
    code, _, err = cli(
        "score",
        "pblind_prime",
        "--fused",
        source,
        "--sources",
        source,
        source,
        "-p",
        "threshold=nan",
    )
    assert (code, err.count("\n")) == (
        2,
        1,
    ) and "threshold='nan' is not a number from 0 to 1" in err
    for timeout in ("inf", "1e10", "1e300", "0", "nan"):
        code, _, err = cli("run", "--timeout", timeout, "-o", tmp_path / "run")
        assert code == 2 and err.count("\n") == 1, err
        assert "expected a number of seconds > 0 and ≤ 1000000" in err
    assert not (tmp_path / "run").exists()


def test_list_shows_the_ranges(cli):
    code, out, _ = cli("list", "algorithms")
    assert code == 0 and "levels=4 [1, 16]" in out and "nbins=256 [2, 1048576]" in out
