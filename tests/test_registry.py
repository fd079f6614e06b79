"""The plugin registry: parameters, variants, validation, listing."""

import numpy as np
import pytest

import fusebench
from fusebench.errors import FuseBenchError, ParameterError, UnknownNameError
from fusebench.registry import Registry, split_spec


@pytest.fixture
def registry():
    # builtin_modules names a module with no plugins, so only what the test registers exists
    return Registry(
        "algorithm", "fusebench.test-none", ("fusebench.errors",), reserved=("sources",)
    )


def test_parameters_come_from_the_signature(registry):
    @registry.register("blend")
    def blend(sources, *, weight=0.5, levels=4, rule="max-abs", flip=False):
        """Blend two sources.

        More text.
        """
        return sources[0]

    plugin = registry.get("blend")
    assert plugin.key == "blend:default"
    assert plugin.params == {"weight": 0.5, "levels": 4, "rule": "max-abs", "flip": False}
    assert plugin.description == "Blend two sources."


def test_bind_coerces_strings_to_the_default_type(registry):
    @registry.register("blend")
    def blend(sources, *, weight=0.5, levels=4, rule="max-abs", flip=False, sizes=(3, 5), names=()):
        return sources[0]

    bound = registry.get("blend").bind(
        {
            "weight": "0.25",
            "levels": "3",
            "rule": "consistency",
            "flip": "yes",
            "sizes": "7,9",
            "names": "01, b",
        }
    )
    assert bound == {
        "weight": 0.25,
        "levels": 3,
        "rule": "consistency",
        "flip": True,
        "sizes": (7, 9),
        "names": ("01", "b"),
    }
    with pytest.raises(ParameterError, match="levels='three' is not an integer from"):
        registry.get("blend").bind({"levels": "three"})


def test_unknown_parameter_lists_the_valid_ones(registry):
    @registry.register("blend")
    def blend(sources, *, weight=0.5, levels=4):
        return sources[0]

    with pytest.raises(
        UnknownNameError, match=r"unknown parameter\(s\) colour; valid: levels, weight"
    ):
        registry.get("blend").bind({"colour": 1})


def test_choices_are_enforced(registry):
    @registry.register("blend", choices={"rule": ("a", "b")})
    def blend(sources, *, rule="a"):
        return sources[0]

    assert registry.get("blend").bind({"rule": "b"})["rule"] == "b"
    with pytest.raises(ParameterError, match="rule='c' is not one of 'a', 'b'"):
        registry.get("blend").bind({"rule": "c"})


def test_variants_pin_parameters_and_the_first_is_default(registry):
    @registry.register(
        "ratio", variants={"rockinger": {"select": "ratio"}, "toet": {"select": "ratio-1"}}
    )
    def ratio(sources, *, select="ratio", levels=4):
        return sources[0]

    assert registry.default_variant("ratio") == "rockinger"
    assert registry.get("ratio").bind({})["select"] == "ratio"
    assert registry.get("ratio:toet").bind({"levels": 2}) == {"select": "ratio-1", "levels": 2}
    assert registry.get("ratio", "toet").params == {"levels": 4}
    with pytest.raises(ParameterError, match="fixed by the variant"):
        registry.get("ratio:toet").bind({"select": "ratio"})
    with pytest.raises(UnknownNameError, match="unknown variant 'x'.*valid: rockinger, toet"):
        registry.get("ratio:x")


def test_separate_functions_can_be_variants_of_one_name(registry):
    @registry.register("q")
    def q_default(sources):
        return 1

    @registry.register("q", variants={"other": {}})
    def q_other(sources):
        return 2

    assert registry.get("q").func is q_default
    assert registry.get("q:other").func is q_other
    assert [p.key for p in registry] == ["q:default", "q:other"]


def test_unknown_name_lists_registered_names(registry):
    @registry.register("alpha")
    def alpha(sources):
        return sources[0]

    with pytest.raises(UnknownNameError, match="unknown algorithm 'beta'; valid: alpha"):
        registry.get("beta")


def test_double_registration_by_another_function_is_refused(registry):
    @registry.register("alpha")
    def alpha(sources):
        return sources[0]

    with pytest.raises(FuseBenchError, match="registered twice"):

        @registry.register("alpha")
        def alpha_again(sources):
            return sources[0]


def test_parameters_need_defaults(registry):
    with pytest.raises(TypeError, match="needs a default"):

        @registry.register("broken")
        def broken(sources, weight):
            return sources[0]


def test_split_spec():
    assert split_spec("qabf:liu2012") == ("qabf", "liu2012")
    assert split_spec("qabf", "liu2012") == ("qabf", "liu2012")
    assert split_spec("qabf") == ("qabf", None)
    with pytest.raises(ParameterError):
        split_spec("qabf:liu2012", "hong2007")


def test_builtin_listing_has_metadata():
    import fusebench

    names = {a["name"] for a in fusebench.list_algorithms()}
    assert {
        "laplacian",
        "gradient",
        "rolp",
        "dwt",
        "sidwt",
        "steerable",
        "average",
        "maximum",
        "pca",
        "select",
    } <= names
    metrics = {(m["name"], m["variant"]): m for m in fusebench.list_metrics()}
    assert metrics[("rmse", "default")]["direction"] == "lower"
    assert metrics[("ssim", "default")]["direction"] == "higher"
    assert all(m["kind"] in ("reference", "blind", "target", "fused") for m in metrics.values())
    assert metrics[("target_contrast", "default")]["inputs"] == (
        "fused",
        "target_mask",
        "data_range",
    )
    assert {"bars", "multifocus", "irvis", "distortions"} <= {
        d["name"] for d in fusebench.list_datasets()
    }
    rolp = {(a["name"], a["variant"]) for a in fusebench.list_algorithms() if a["name"] == "rolp"}
    assert rolp == {("rolp", "rockinger"), ("rolp", "toet")}
    assert np.isfinite(metrics[("ssim", "default")]["range"][1])


# --- the typed metric contract -------------------------------------------------------------------


def test_metric_inputs_that_contradict_the_kind_fail_at_registration():
    from fusebench.errors import RegistrationError
    from fusebench.registry import register_metric

    with pytest.raises(
        RegistrationError,
        match=r"metric t_contract_ref:default \(kind 'reference'\): "
        r"its function takes sources",
    ):

        @register_metric("t_contract_ref", direction="lower", kind="reference")
        def bad_reference(fused, reference, sources):
            return 0.0

    with pytest.raises(RegistrationError, match="does not take sources"):

        @register_metric("t_contract_blind", direction="higher", kind="blind")
        def bad_blind(fused, data_range):
            return 0.0

    with pytest.raises(RegistrationError, match="never given"):

        @register_metric("t_contract_fused", direction="higher", kind="fused")
        def bad_fused(fused, sources):
            return 0.0

    with pytest.raises(RegistrationError, match="needs kind="):

        @register_metric("t_contract_nokind", direction="higher")
        def no_kind(fused):
            return 0.0

    from fusebench.registry import METRICS

    assert not {"t_contract_ref", "t_contract_blind", "t_contract_fused"} & set(METRICS.names())


def test_variants_inherit_the_default_and_say_how_they_differ(capsys):
    import fusebench
    from fusebench import cli
    from fusebench.registry import METRICS, register_metric

    @register_metric(
        "t_contract_mean",
        variant="double",
        pins={"factor": 2.0},
        citation="doubling, 2026",
        summary="twice the mean",
    )
    @register_metric(
        "t_contract_mean", kind="fused", direction="higher", range=(0, 255), citation="means, 2025"
    )
    def mean_level(fused, factor=1.0):
        """Mean grey level of the fused image."""
        return float(factor * np.mean(fused))

    default, double = METRICS.get("t_contract_mean"), METRICS.get("t_contract_mean:double")
    assert default.info.inputs == double.info.inputs == ("fused",)
    assert (double.info.kind, double.info.direction, double.info.range) == (
        "fused",
        "higher",
        (0, 255),
    )
    assert (default.info.summary, double.info.summary) == (
        "Mean grey level of the fused image.",
        "twice the mean",
    )
    assert double.info.citation == "doubling, 2026" and default.info.citation == "means, 2025"
    image = np.arange(16.0).reshape(4, 4)
    assert fusebench.score("t_contract_mean:double", image) == 15.0  # no sources needed
    with pytest.raises(fusebench.ParameterError, match="fixed by the variant"):
        fusebench.score("t_contract_mean:double", image, factor=3.0)
    assert cli.main(["list", "metrics"]) == 0
    listing = capsys.readouterr().out
    assert "t_contract_mean:double" in listing and "twice the mean" in listing
    assert "higher is better; fused; range [0, 255]" in listing and "ref: doubling, 2026" in listing


def test_fused_metrics_score_from_the_command_line_without_sources(tmp_path, capsys):
    import fusebench
    from fusebench import cli
    from fusebench.registry import register_metric

    @register_metric("t_contract_max", kind="fused", direction="higher")
    def maximum_level(fused):
        return float(np.max(fused))

    image = np.zeros((8, 8))
    image[2, 3] = 200
    fusebench.write_image(tmp_path / "f.png", image)
    assert cli.main(["score", "t_contract_max", "--fused", str(tmp_path / "f.png")]) == 0
    assert capsys.readouterr().out.strip() == "200.0"


def test_unknown_names_suggest_close_ones():
    import fusebench

    with pytest.raises(UnknownNameError, match="unknown metric 'ssmi'; did you mean ssim"):
        fusebench.score("ssmi", np.zeros((4, 4)))
    with pytest.raises(UnknownNameError, match="unknown metric 'nmii'"):
        fusebench.score("nmii:liu2012", np.zeros((4, 4)))
    with pytest.raises(
        UnknownNameError, match="unknown variant 'liu2021' of metric 'qabf'; did you mean liu2012"
    ):
        fusebench.score("qabf:liu2021", np.zeros((4, 4)))


def test_registered_citations_become_the_docstring_s_references(scoped_registries):
    @fusebench.register_metric(
        "t_cited", variant="copy", citation="B. Copy, 2020", summary="a copy"
    )
    @fusebench.register_metric(
        "t_cited", kind="fused", direction="higher", citation="A. Author, 2001"
    )
    def cited(fused):
        """A metric.

        Returns
        -------
        float
        """
        return 0.0

    @fusebench.register_metric(
        "t_cites_itself", kind="fused", direction="higher", citation="C. Elsewhere, 1999"
    )
    def cites_itself(fused):
        """A metric with its own references.

        References
        ----------
        .. [1] The paper.
        """
        return 0.0

    lines = [line.strip() for line in cited.__doc__.splitlines() if line.strip()]
    assert lines[-4:] == [
        "References",
        "----------",
        ".. [1] A. Author, 2001",
        ".. [2] B. Copy, 2020",
    ]
    assert "C. Elsewhere" not in cites_itself.__doc__
