"""Concealed-weapon detection, mosaic and the generated ``cwd`` scenes (docs/applications.md)."""

import itertools

import numpy as np
import pytest
from scipy import ndimage
from skimage.metrics import structural_similarity

from fusebench.applications import cwd as algorithm
from fusebench.applications.cwd import (
    accuracy_reliability,
    cluster_intensities,
    detect_weapon,
    fcm_memberships,
    fuzzy_c_means,
    optimal_partition,
)
from fusebench.datasets import cwd as dataset
from fusebench.datasets.common import spatial_gaussian
from fusebench.errors import ParameterError
from fusebench.registry import ALGORITHMS, DATASETS

# Measured on cwd(count=4, seed=0) (hot weapon) at the default K = 8, mean over the scenes
# (accuracy, reliability): fcm (0.90, 0.98), kmeans (0.83, 0.99), gmm (0.68, 1.00). FCM's
# memberships fall off as 1/d², so its weapon class (membership > 0.1) reaches down into the
# warmest skin and the mean-of-members threshold lands on the weapon's rim (0.5–0.8 of its
# contrast): the weapon is found but for part of the rim, with a few warm-skin false alarms.
# k-means' hard and the GMM's Gaussian memberships give a narrower class whose mean lies nearer
# the weapon's core, which costs them more of the rim. The bounds sit 0.05 below.
EXPECTED = {"fcm": (0.85, 0.93), "kmeans": (0.78, 0.94), "gmm": (0.63, 0.95)}


@pytest.fixture(scope="module")
def scenes():
    return list(dataset.cwd(count=4, seed=0))


def test_fcm_two_cluster_toy():
    rng = np.random.default_rng(1)
    values = np.r_[rng.normal(10, 1, 600), rng.normal(50, 1, 200)]
    centres, memberships = cluster_intensities(values.reshape(40, 20), clusters=2)
    assert centres == pytest.approx([values[:600].mean(), values[600:].mean()], abs=0.1)
    np.testing.assert_allclose(memberships.sum(axis=0), 1.0)
    labels = memberships.reshape(2, -1).argmax(axis=0)
    assert (labels == np.r_[np.zeros(600), np.ones(200)]).all()


def test_optimal_partition_is_exact():
    rng = np.random.default_rng(2)
    for _ in range(50):
        size, clusters = int(rng.integers(1, 9)), int(rng.integers(1, 5))
        values = np.sort(rng.choice(60, size, replace=False)).astype(float)
        weights = rng.integers(1, 10, size).astype(float)
        labels = optimal_partition(values, weights, clusters)
        groups = min(clusters, size)
        assert np.unique(labels).tolist() == list(range(groups)) and (np.diff(labels) >= 0).all()

        def cost(labels, values=values, weights=weights, groups=groups):
            return sum(
                np.cov(values[labels == g], aweights=weights[labels == g], bias=True)
                * weights[labels == g].sum()
                for g in range(groups)
                if (labels == g).sum() > 1
            )

        best = min(
            cost(np.searchsorted(np.array(cuts), np.arange(size), side="right"))
            for cuts in itertools.combinations(range(1, size), groups - 1)
        )
        assert cost(labels) == pytest.approx(best, abs=1e-9)


def test_fcm_start_reaches_the_best_optimum(scenes):
    """From the starting partition FCM ends where the best of 20 random starts ends."""
    values, counts = np.unique(scenes[0].sources[1], return_counts=True)
    weights = counts.astype(float)

    def objective(centres):
        u = fcm_memberships(values, centres)
        return float((u**2 * (values[None, :] - centres[:, None]) ** 2 * weights).sum())

    centres, _ = cluster_intensities(scenes[0].sources[1], clusters=8)
    rng = np.random.default_rng(0)
    best = min(
        objective(
            fuzzy_c_means(values, np.sort(rng.choice(values, 8, replace=False)), weights=weights)
        )
        for _ in range(20)
    )
    assert objective(centres) <= best * 1.005


@pytest.mark.parametrize("clustering", algorithm.CLUSTERINGS)
def test_deterministic(scenes, clustering):
    first = detect_weapon(*scenes[0].sources, clustering=clustering)
    second = detect_weapon(*scenes[0].sources, clustering=clustering)
    np.testing.assert_array_equal(first.mask, second.mask)
    np.testing.assert_array_equal(first.mosaic, second.mosaic)
    assert first.memberships.shape == (8, *scenes[0].sources[0].shape)
    np.testing.assert_allclose(first.memberships.sum(axis=0), 1.0)


def test_accuracy_reliability_hand_cases():
    truth = np.zeros((4, 4), bool)
    truth[:2, :2] = True  # 4 pixels
    detected = np.zeros((4, 4), bool)
    detected[:2, :1] = True  # 2 of them
    detected[3, 3] = True  # and one false alarm
    assert accuracy_reliability(truth, detected) == pytest.approx((0.5, 2 / 3))
    assert accuracy_reliability(truth, truth) == (1.0, 1.0)
    empty = np.zeros_like(truth)
    assert accuracy_reliability(truth, empty) == (0.0, 1.0)
    assert accuracy_reliability(empty, detected) == (1.0, 0.0)
    assert accuracy_reliability(empty, empty) == (1.0, 1.0)


@pytest.mark.slow
@pytest.mark.parametrize("clustering", algorithm.CLUSTERINGS)
def test_detects_the_weapon(scenes, clustering):
    scores = np.array(
        [
            accuracy_reliability(
                s.meta["weapon_mask"], detect_weapon(*s.sources, clustering=clustering).mask
            )
            for s in scenes
        ]
    )
    accuracy, reliability = scores.mean(axis=0)
    least_accuracy, least_reliability = EXPECTED[clustering]
    assert accuracy >= least_accuracy
    assert reliability >= least_reliability  # false alarms 1 − reliability


def test_cold_weapon():
    # Colder than anything else, the weapon has a class of its own at K = 8: the threshold is the
    # weapon's own mean and the detection its core without the blurred rim (measured 0.76, 1.00).
    scenes = list(dataset.cwd(count=2, weapon="cold"))
    scores = np.array(
        [
            accuracy_reliability(
                s.meta["weapon_mask"], detect_weapon(*s.sources, weapon="cold").mask
            )
            for s in scenes
        ]
    )
    assert scores[:, 0].mean() >= 0.7 and scores[:, 1].mean() >= 0.95


@pytest.mark.slow
@pytest.mark.parametrize("combine", algorithm.COMBINATIONS)
@pytest.mark.parametrize("pyramid", algorithm.PYRAMIDS)
def test_mosaic_keeps_visible_outside_mask(scenes, pyramid, combine):
    for sample in scenes:
        visible = sample.sources[0]
        detection = detect_weapon(*sample.sources, pyramid=pyramid, combine=combine)
        outside = ~ndimage.binary_dilation(detection.mask, iterations=12)
        _, ssim_map = structural_similarity(visible, detection.mosaic, data_range=255, full=True)
        assert ssim_map[outside].mean() >= 0.95
        inside = detection.mask
        assert (
            np.abs(detection.mosaic[inside] - sample.sources[1][inside]).mean()
            < np.abs(visible[inside] - sample.sources[1][inside]).mean()
        )


@pytest.mark.parametrize("pyramid", algorithm.PYRAMIDS)
def test_combinations_on_empty_and_full_masks(pyramid):
    rng = np.random.default_rng(5)
    visible, infrared = rng.uniform(0, 255, (2, 64, 64))
    empty, full = np.zeros((64, 64), bool), np.ones((64, 64), bool)

    def rebuilt(image):
        """The image through the pyramid (exact for the Laplacian, not the steerable pyramid)."""
        return algorithm.mosaic(image, image, empty, pyramid=pyramid)

    if pyramid == "laplacian":
        np.testing.assert_allclose(rebuilt(visible), visible, atol=1e-9)
    for combine in algorithm.COMBINATIONS:
        np.testing.assert_allclose(
            algorithm.mosaic(visible, infrared, empty, pyramid=pyramid, combine=combine),
            rebuilt(visible),
            atol=1e-9,
        )
    for combine in ("spline", "binary"):
        np.testing.assert_allclose(
            algorithm.mosaic(visible, infrared, full, pyramid=pyramid, combine=combine),
            rebuilt(infrared),
            atol=1e-9,
        )
    # "select" over the whole frame: the larger detail of either image on the infrared base,
    # so it keeps more of the visible image's detail than the infrared image does
    selected = algorithm.mosaic(visible, infrared, full, pyramid=pyramid, combine="select")

    def detail(image):
        return image - ndimage.gaussian_filter(image, 2)

    assert (
        np.corrcoef(detail(selected).ravel(), detail(visible).ravel())[0, 1]
        > np.corrcoef(detail(infrared).ravel(), detail(visible).ravel())[0, 1] + 0.3
    )
    with pytest.raises(ParameterError, match="combine"):
        algorithm.mosaic(visible, infrared, full, combine="paste")


@pytest.mark.slow
def test_binary_combination_cuts_harder_than_the_spline(scenes):
    """A binary mask at every level leaves a sharper seam: the mosaic changes more steeply across
    the mask border than with the smooth weights."""
    for sample in scenes:
        mask = sample.meta["weapon_mask"]
        ring = ndimage.binary_dilation(mask, iterations=2) & ~ndimage.binary_erosion(
            mask, iterations=2
        )
        steep = {}
        for combine in ("spline", "binary"):
            image = algorithm.mosaic(*sample.sources, mask, combine=combine)
            steep[combine] = np.hypot(*np.gradient(image))[ring].mean()
        assert steep["binary"] > steep["spline"]


@pytest.mark.slow
def test_cluster_number_sweep(scenes):
    """Thesis table 4.2 with FCM, K = 2..10 (measured accuracy / reliability):

    K=2 1.00/0.12, 3 1.00/0.24, 4 1.00/0.51, 5 1.00/0.54, 6 0.96/0.77, 7 0.92/0.98, 8 0.90/0.98,
    9 0.82/0.98, 10 0.74/1.00.
    """
    ks = range(2, 11)
    table = {
        k: np.mean(
            [
                accuracy_reliability(
                    s.meta["weapon_mask"],
                    detect_weapon(*s.sources, clusters=k, pyramid="laplacian").mask,
                )
                for s in scenes
            ],
            axis=0,
        )
        for k in ks
    }
    accuracy = {k: a for k, (a, _) in table.items()}
    reliability = {k: r for k, (_, r) in table.items()}
    # too few clusters: the warm body joins the weapon class and its upper part is detected too
    assert accuracy[2] >= 0.95 and reliability[2] <= 0.3
    assert reliability[2] < reliability[4] < reliability[8]
    assert min(accuracy[k] for k in range(2, 9)) >= 0.85
    # from K = 9–10 the weapon has a class of its own: no false alarms, but the threshold is the
    # weapon's own mean and the rim is lost; the weapon's core is still found
    assert reliability[10] >= 0.99 and 0.65 <= accuracy[10] < accuracy[8]


@pytest.mark.slow
@pytest.mark.parametrize("pyramid", algorithm.PYRAMIDS)
def test_any_size(pyramid):
    rng = np.random.default_rng(3)
    visible = rng.uniform(0, 255, (97, 131))
    infrared = ndimage.gaussian_filter(rng.uniform(0, 100, (97, 131)), 3)
    infrared[40:50, 60:80] = 230
    detection = detect_weapon(visible, infrared, pyramid=pyramid, levels=3)
    assert detection.mask.shape == detection.mosaic.shape == (97, 131)
    assert detection.mask[42:48, 62:78].all()


def test_registered(scenes):
    plugin = ALGORITHMS.get("cwd")
    fused = plugin.func(scenes[0].sources, **plugin.bind({"clustering": "kmeans"}))
    assert fused.shape == scenes[0].sources[0].shape
    samples = list(
        DATASETS.get("cwd").func(**DATASETS.get("cwd").bind({"count": "2", "size": "64"}))
    )
    assert [s.id for s in samples] == ["scene01", "scene02"]
    sample = samples[0]
    assert sample.source_names == ("visible", "infrared") and sample.reference is None
    assert sample.meta["weapon_mask"].any()
    assert not (sample.meta["weapon_mask"] & ~sample.meta["body_mask"]).any()


def test_ground_truth_is_the_half_contrast_region(scenes):
    """The silhouette is where the imaged weapon's contrast dominates, and the weapon is the
    hottest thing in the scene, as the rule "highest centre = weapon" presumes."""
    for sample in scenes:
        truth = sample.meta["weapon_mask"]
        half = spatial_gaussian(truth.astype(float), dataset.INFRARED_BLUR) >= 0.5
        assert np.count_nonzero(truth ^ half) <= 0.01 * np.count_nonzero(truth)
        infrared = sample.sources[1]
        assert np.median(infrared[truth]) > infrared[~truth].max()


def test_detection_algorithm_skips_the_mosaic(scenes):
    """``cwd_detection`` is :func:`locate_weapon`'s mask: the mosaic and its parameters are not
    part of it, so configurations differing only in them cannot exist."""
    from fusebench import fuse
    from fusebench.applications.cwd import locate_weapon
    from fusebench.errors import FuseBenchError

    visible, infrared = scenes[1].sources
    full = detect_weapon(visible, infrared, clusters=5, clustering="kmeans", pyramid="laplacian")
    located = locate_weapon(infrared, clusters=5, clustering="kmeans")
    np.testing.assert_array_equal(located.mask, full.mask)
    assert located.mosaic is None and located.threshold == full.threshold
    detected = fuse([visible, infrared], "cwd_detection", clusters=5, clustering="kmeans")
    np.testing.assert_array_equal(detected, full.mask.astype(np.float64))
    with pytest.raises(FuseBenchError, match="pyramid"):
        fuse([visible, infrared], "cwd_detection", pyramid="laplacian")
