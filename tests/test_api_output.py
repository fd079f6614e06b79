"""The API gives the suites' numbers: ``fuse(output=...)``, ``score_many``, ``FeatureCache``, and
``fusebench fuse`` writing what ``fuse(output="image")`` returns."""

import numpy as np
import pytest

import fusebench
from fusebench.bench import parse_suite, run_suite
from fusebench.errors import InputError, ParameterError, UnknownNameError
from fusebench.images import read_image, write_image
from fusebench.metrics.features import FeatureCache

METRICS = ["rmse", "psnr", "ssim", "qabf", "mi_qu"]
ALGORITHMS = ["laplacian", "average"]
# phase-congruency metrics: pref and fssim of fused and reference, pblind of fused and sources
PC_METRICS = ["pref", "fssim", "pblind"]


@pytest.fixture(scope="module")
def pair():
    return fusebench.load_dataset("multifocus", mask="blobs", images=("camera",), size=64)[0]


def test_feature_cache_is_exported():
    assert fusebench.FeatureCache is FeatureCache
    assert {"FeatureCache", "score_many"} <= set(fusebench.__all__)


def test_raw_is_the_default_and_image_is_the_suites_output_policy(pair):
    raw = fusebench.fuse(pair.sources, "laplacian", levels=3)
    assert raw.min() < 0 or raw.max() > 255 or not np.array_equal(raw, raw.round())
    np.testing.assert_array_equal(
        fusebench.fuse(pair.sources, "laplacian", levels=3, output="raw"), raw
    )
    image = fusebench.fuse(
        pair.sources, "laplacian", levels=3, output="image", data_range=pair.data_range
    )
    np.testing.assert_array_equal(image, np.round(np.clip(raw, 0, 255)))
    # 16-bit and float data are clipped to their own range; float data is not rounded
    scaled = [source * 257 for source in pair.sources]
    wide = fusebench.fuse(scaled, "laplacian", levels=3, output="image", data_range=65535)
    np.testing.assert_array_equal(
        wide, np.round(np.clip(fusebench.fuse(scaled, "laplacian", levels=3), 0, 65535))
    )
    unit = [source / 255 for source in pair.sources]
    fine = fusebench.fuse(unit, "laplacian", levels=3, output="image", data_range=1.0)
    assert fine.min() == 0 and fine.max() <= 1 and not np.array_equal(fine, fine.round())


@pytest.mark.parametrize(
    "options, message",
    [
        ({"output": "png"}, "output must be 'image' or 'raw', not 'png'"),
        ({"output": "image", "data_range": 0}, "data_range must be positive, got 0"),
        ({"output": "image", "data_range": float("nan")}, "data_range must be positive"),
    ],
)
def test_fuse_rejects_a_bad_output_or_range_before_fusing(pair, options, message):
    with pytest.raises(InputError, match=message):
        fusebench.fuse(pair.sources, "laplacian", **options)


def test_fused_images_score_as_the_suite_stores_them(pair, tmp_path):
    """The check of issue 16: fuse(output="image") then score equals the suite's score."""
    suite = parse_suite(
        {
            "suite": {"metrics": METRICS},
            "datasets": [{"name": "multifocus", "mask": "blobs", "images": ["camera"], "size": 64}],
            "algorithms": [{"name": "laplacian", "levels": 3}, "average"],
        },
        run_dir=tmp_path / "run",
    )
    results = run_suite(suite, workers=1, progress=False).results
    assert set(results["status"]) == {"ok"}
    stored = results.set_index(["algorithm", "metric"])["value"]
    differs = False
    configurations = [
        ("laplacian(levels=3)", "laplacian", {"levels": 3}),
        ("average", "average", {}),
    ]
    for label, algorithm, params in configurations:
        options = dict(sources=pair.sources, reference=pair.reference, data_range=255)
        image = fusebench.fuse(pair.sources, algorithm, output="image", data_range=255, **params)
        scores = fusebench.score_many(METRICS, image, **options)
        assert scores == {metric: stored[label, metric] for metric in METRICS}  # bit for bit
        raw = fusebench.fuse(pair.sources, algorithm, **params)
        differs |= fusebench.score_many(METRICS, raw, **options) != scores
    assert differs, "the raw output scores as the image does: the test shows nothing"


def test_score_many_equals_separate_scores_and_computes_shared_features_once(pair):
    fused = fusebench.fuse(pair.sources, "laplacian", output="image", data_range=255)
    options = dict(sources=pair.sources, reference=pair.reference, data_range=255)
    shared = FeatureCache()
    together = fusebench.score_many(PC_METRICS + ["te"], fused, features=shared, **options)
    apart, separate = {}, []
    for metric in PC_METRICS + ["te"]:
        separate.append(FeatureCache())
        apart[metric] = fusebench.score(metric, fused, features=separate[-1], **options)
    assert together == apart and list(together) == PC_METRICS + ["te"]
    # phase congruency of four images (fused, reference, two sources), each computed once
    assert shared.computed["phase_congruency"] == 4
    assert sum(cache.computed["phase_congruency"] for cache in separate) == 2 + 2 + 3
    # the cache goes on serving later calls: nothing is computed again
    before = dict(shared.computed)
    fusebench.score_many(PC_METRICS, fused, features=shared, **options)
    assert dict(shared.computed) == before


def test_score_many_passes_each_metric_its_parameters(pair):
    fused = fusebench.fuse(pair.sources, "average")
    scores = fusebench.score_many(
        ["te", "qabf:hong2007"], fused, sources=pair.sources, params={"te": {"q": 1.5}}
    )
    assert scores["te"] == fusebench.score("te", fused, sources=pair.sources, q=1.5)
    assert scores["te"] != fusebench.score("te", fused, sources=pair.sources)
    assert scores["qabf:hong2007"] == fusebench.score("qabf:hong2007", fused, sources=pair.sources)


@pytest.mark.parametrize(
    "metrics, params, error, message",
    [
        ("ssim", None, ParameterError, "not the string 'ssim'"),
        (["ssim", "rmse", "ssim"], None, ParameterError, "metrics lists 'ssim' more than once"),
        (["ssim"], {"te": {"q": 2}}, ParameterError, "params names 'te', which metrics"),
        (["ssim", "sssim"], None, UnknownNameError, "unknown metric 'sssim'; did you mean ssim"),
        (["ssim", "te"], {"te": {"p": 2}}, UnknownNameError, "unknown parameter"),
    ],
)
def test_score_many_checks_every_name_before_computing(pair, metrics, params, error, message):
    features = FeatureCache()
    with pytest.raises(error, match=message):
        fusebench.score_many(
            metrics, pair.reference, reference=pair.reference, params=params, features=features
        )
    assert not features.computed


def test_the_fuse_command_writes_what_fuse_image_returns(tmp_path, cli, pair):
    paths = [write_image(tmp_path / f"{n}.png", source) for n, source in enumerate(pair.sources)]
    code, out, err = cli(
        "fuse", *paths, "-a", "laplacian", "-p", "levels=3", "-o", tmp_path / "f.png"
    )
    assert code == 0, err
    expected = fusebench.fuse(pair.sources, "laplacian", levels=3, output="image", data_range=255)
    np.testing.assert_array_equal(read_image(tmp_path / "f.png")[0], expected)
    code, _, err = cli(
        "fuse", *paths, "-a", "average", "-p", "output=raw", "-o", tmp_path / "g.png"
    )
    assert code == 2 and "--param output: not an algorithm parameter" in err
