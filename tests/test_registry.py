"""The plugin registry: parameters, variants, validation, listing."""

import numpy as np
import pytest

from fusebench.errors import FuseBenchError, ParameterError, UnknownNameError
from fusebench.registry import Registry, split_spec


@pytest.fixture
def registry():
    # builtin_module points at a module with no plugins, so only what the test registers exists
    return Registry("algorithm", "fusebench.test-none", "fusebench.errors", reserved=("sources",))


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

    bound = registry.get("blend").bind({"weight": "0.25", "levels": "3", "rule": "consistency",
                                        "flip": "yes", "sizes": "7,9", "names": "01, b"})
    assert bound == {"weight": 0.25, "levels": 3, "rule": "consistency", "flip": True,
                     "sizes": (7, 9), "names": ("01", "b")}
    with pytest.raises(ParameterError, match="levels='three' is not a valid int"):
        registry.get("blend").bind({"levels": "three"})


def test_unknown_parameter_lists_the_valid_ones(registry):
    @registry.register("blend")
    def blend(sources, *, weight=0.5, levels=4):
        return sources[0]

    with pytest.raises(UnknownNameError, match=r"unknown parameter\(s\) colour; valid: levels, weight"):
        registry.get("blend").bind({"colour": 1})


def test_choices_are_enforced(registry):
    @registry.register("blend", choices={"rule": ("a", "b")})
    def blend(sources, *, rule="a"):
        return sources[0]

    assert registry.get("blend").bind({"rule": "b"})["rule"] == "b"
    with pytest.raises(ParameterError, match="rule='c' is not one of 'a', 'b'"):
        registry.get("blend").bind({"rule": "c"})


def test_variants_pin_parameters_and_the_first_is_default(registry):
    @registry.register("ratio", variants={"rockinger": {"select": "ratio"}, "toet": {"select": "ratio-1"}})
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
    assert {"laplacian", "gradient", "rolp", "dwt", "sidwt", "steerable", "average", "maximum",
            "pca", "select"} <= names
    metrics = {(m["name"], m["variant"]): m for m in fusebench.list_metrics()}
    assert metrics[("rmse", "default")]["direction"] == "lower"
    assert metrics[("ssim", "default")]["direction"] == "higher"
    assert all(m["kind"] in ("reference", "blind", "target") for m in metrics.values())
    assert metrics[("target_contrast", "default")]["needs"] == ("target_mask",)
    assert {"bars", "multifocus", "irvis", "distortions"} <= {d["name"] for d in fusebench.list_datasets()}
    rolp = {(a["name"], a["variant"]) for a in fusebench.list_algorithms() if a["name"] == "rolp"}
    assert rolp == {("rolp", "rockinger"), ("rolp", "toet")}
    assert np.isfinite(metrics[("ssim", "default")]["range"][1])
