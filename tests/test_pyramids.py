"""Laplacian, gradient and ratio-of-low-pass pyramid fusion (docs/algorithms.md)."""

import time

import numpy as np
import pytest
from scipy import ndimage

import fusebench
from fusebench.algorithms import pyramids
from fusebench.algorithms.pyramids import LAPLACIAN, decompose, expand, reconstruct, reduce
from fusebench.color import luminance
from fusebench.errors import FuseBenchError, InputError, ParameterError, UnknownNameError
from fusebench.registry import ALGORITHMS as ALGORITHM_REGISTRY

ALGORITHMS = ("laplacian", "gradient", "rolp:rockinger", "rolp:toet")
INVERTIBLE = ("laplacian", "rolp:rockinger", "rolp:toet")
RULES = ("max-abs", "salience-match", "consistency")


def smooth_texture(shape, sigma=2.0, seed=0):
    """A smooth random 8-bit-valued image spanning 0..255."""
    field = ndimage.gaussian_filter(np.random.default_rng(seed).standard_normal(shape), sigma)
    return np.round((field - field.min()) / np.ptp(field) * 255)


def bar_pair(size=128, thickness=4, background=20.0, bar=220.0):
    """A horizontal bar (A) and the same bar vertical (B), spanning the middle three quarters."""
    horizontal = np.full((size, size), background)
    start = (size - thickness) // 2
    horizontal[start : start + thickness, size // 8 : size - size // 8] = bar
    return horizontal, horizontal.T.copy()


def psnr(image, reference, peak=255.0):
    return 10 * np.log10(peak**2 / np.mean((image - reference) ** 2))


# --- REDUCE / EXPAND, checked by hand with the 1-D filter w = [1 4 6 4 1]/16 -------------------


def test_reduce_of_an_impulse_is_the_sampled_filter():
    image = np.zeros((8, 8))
    image[4, 4] = 256.0
    # blur = 256 w⊗w centred at (4, 4); rows/columns 2, 4, 6 are kept → 256·w[0,2,4]⊗w[0,2,4]
    expected = np.zeros((4, 4))
    expected[1:, 1:] = [[1, 6, 1], [6, 36, 6], [1, 6, 1]]
    np.testing.assert_allclose(reduce(image), expected, atol=1e-12)


def test_reduce_of_a_ramp_mirrors_the_border_without_repeating_the_edge():
    image = np.tile(np.arange(8.0), (8, 1))  # value = column index
    reduced = reduce(image)
    assert reduced.shape == (4, 4)
    # column 0 sees 2 1 [0] 1 2 → 12/16, column 6 sees 4 5 [6] 7 6 → 94/16; 2 and 4 are unchanged
    np.testing.assert_allclose(reduced[1:3], [[0.75, 2, 4, 5.875]] * 2, atol=1e-12)
    # The toolbox's es2 leaves the corner blocks of the extension at zero. At (0, 0) the two
    # extension rows, filtered along the row, lose their corner taps: (4·1 + 1·2)/16 = 0.375
    # instead of 0.75; the column filter then gives (1 + 4)·0.375/16 + (6 + 4 + 1)·0.75/16.
    assert reduced[0, 0] == pytest.approx((5 * 0.375 + 11 * 0.75) / 16)
    assert reduced[0, 2] == pytest.approx(4.0)


def test_expand_of_an_impulse_is_the_doubled_filter_mirrored_at_the_border():
    image = np.zeros((4, 4))
    image[1, 1] = 1.0  # lands at (2, 2) of the zero-inserted 8×8 grid
    # 1-D: 2w = [.125 .5 .75 .5 .125] centred at 2; position 0 also receives the mirrored tap of 2
    profile = np.array([0.125 + 0.125, 0.5, 0.75, 0.5, 0.125, 0, 0, 0])
    expected = np.outer(profile, profile)
    # es2's zero corner removes the mirrored (−2, −2) sample: 0.125·0.125 + 0.125·0.25
    expected[0, 0] = 3 / 64
    expanded = expand(image)
    assert expanded.shape == (8, 8)
    np.testing.assert_allclose(expanded, expected, atol=1e-12)


def test_odd_sizes_are_extended_by_one_mirrored_row_and_column():
    image = np.random.default_rng(1).random((5, 7))
    even = pyramids.extend_to_even(image)
    assert even.shape == (6, 8)
    np.testing.assert_array_equal(even[5, :7], image[3])  # the row before the last, not the last
    np.testing.assert_array_equal(even[:5, 7], image[:, 5])
    assert reduce(image).shape == (3, 4)


# --- Reconstruction ---------------------------------------------------------------------------


@pytest.mark.parametrize("levels", [1, 2, 3, 4])
def test_laplacian_round_trip_is_exact_on_odd_non_square_sizes(levels):
    image = np.random.default_rng(levels).random((37, 53)) * 255
    pyramid = decompose(image, levels, LAPLACIAN)
    assert len(pyramid.bands) == levels
    assert pyramid.shapes[:2] == [(37, 53), (19, 27)][:levels]
    assert pyramid.bands[0][0].shape == (38, 54)  # bands live on the even-extended grid
    np.testing.assert_allclose(reconstruct(pyramid, LAPLACIAN), image, atol=1e-10)


@pytest.mark.parametrize("algorithm", INVERTIBLE)
@pytest.mark.parametrize("rule", RULES)
def test_identical_sources_come_back_exactly_from_invertible_pyramids(algorithm, rule):
    image = smooth_texture((37, 53))
    fused = fusebench.fuse([image, image], algorithm, rule=rule)
    np.testing.assert_allclose(fused, image, atol=1e-10)


def test_gradient_details_sum_to_the_filter_subtract_laplacian():
    # −⅛ Σ_l (d_l∗d_l) = δ − v⊗v and (δ − v⊗v)(δ + v⊗v) = δ − w⊗w: with identical sources and one
    # level the gradient pyramid returns EXPAND(REDUCE(M)) + M − w∗M. Exact away from the corners,
    # where es2's zero corner blocks break the identity.
    image = smooth_texture((40, 56), sigma=1.5)
    fused = fusebench.fuse([image, image], "gradient", levels=1)
    taps = pyramids.LOWPASS_TAPS
    blurred = ndimage.convolve1d(
        ndimage.convolve1d(image, taps, axis=1, mode="mirror"), taps, axis=0, mode="mirror"
    )
    expected = expand(reduce(image)) + image - blurred
    away_from_corners = np.ones(image.shape, bool)
    for rows in (slice(0, 2), slice(-2, None)):
        for cols in (slice(0, 2), slice(-2, None)):
            away_from_corners[rows, cols] = False
    np.testing.assert_allclose(fused[away_from_corners], expected[away_from_corners], atol=1e-10)


@pytest.mark.parametrize("levels", [1, 3])
def test_gradient_reproduces_a_constant_image_except_in_corner_squares(levels):
    image = np.full((128, 96), 100.0)
    fused = fusebench.fuse([image, image], "gradient", levels=levels)
    # The zero corners of es2 darken every low-pass level's corners and the gradient detail does
    # not cancel that (the toolbox's fusegrd does the same: −17 grey levels at the bottom-right
    # pixel for 1 level); the effect stays within 3·2^levels pixels of each corner, everything
    # else is exact.
    margin = 3 * 2**levels
    rows, cols = np.indices(image.shape)
    near_corner = (np.minimum(rows, 127 - rows) < margin) & (np.minimum(cols, 95 - cols) < margin)
    np.testing.assert_allclose(fused[~near_corner], 100.0, atol=1e-10)
    assert np.abs(fused[near_corner] - 100.0).max() > 1.0


def test_gradient_is_close_but_not_exact_on_identical_textured_sources():
    image = smooth_texture((128, 128))
    fused = fusebench.fuse([image, image], "gradient", levels=4)
    # Not invertible: EXPAND(REDUCE(M)) + (M − w∗M) ≠ M loses contrast at every level. On
    # smooth textures (σ = 2 px) the loss measures 26.4–28.3 dB PSNR over six seeds (27.3 for this
    # one): assert the method stays there, far from exact but faithful in structure.
    assert 25.0 < psnr(fused, image) < 30.0
    assert np.corrcoef(fused.ravel(), image.ravel())[0, 1] > 0.98


def test_gradient_reproduces_a_linear_ramp_away_from_the_borders():
    ramp = np.add.outer(np.arange(128.0), 0.5 * np.arange(128.0))
    fused = fusebench.fuse([ramp, ramp], "gradient", levels=4)
    # all second differences of a ramp vanish and w interpolates it exactly; only the mirrored
    # borders (which fold the ramp) disturb it, up to 64 pixels in at 4 levels
    np.testing.assert_allclose(fused[64:-64, 64:-64], ramp[64:-64, 64:-64], atol=1e-9)


# --- Fusion behaviour ---------------------------------------------------------------------------

# Mean |fused − max| in the bar cores, as a fraction of the bar contrast. The Laplacian loses only
# what the averaged base holds. The ratio pyramids rebuild multiplicatively, so averaging the base
# scales a bar by mean(base)/base_A (~25 % here). The gradient pyramid also loses ~30 % when it
# rebuilds the ideal cross from itself (it is not invertible); its fusion is within 8 % of that.
BAR_TOLERANCES = {"laplacian": 0.08, "gradient": 0.35, "rolp:rockinger": 0.3, "rolp:toet": 0.3}


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_bars_pair_keeps_both_bars(algorithm):
    size, thickness, background, bar = 128, 4, 20.0, 220.0
    horizontal, vertical = bar_pair(size, thickness, background, bar)
    ideal = np.maximum(horizontal, vertical)
    fused = fusebench.fuse([horizontal, vertical], algorithm)
    assert fused.shape == (size, size)
    # bar cores: both bars, away from their crossing and their ends
    start = (size - thickness) // 2
    core = np.zeros((size, size), bool)
    core[start : start + thickness, size // 8 + 8 : start - 8] = True
    core[start : start + thickness, start + thickness + 8 : size - size // 8 - 8] = True
    core |= core.T
    contrast = bar - background
    deviation = np.abs(fused - ideal)[core] / contrast
    assert deviation.mean() <= BAR_TOLERANCES[algorithm]
    # both bars stay far brighter than averaging would leave them (background + contrast/2)
    assert fused[core].min() > background + 0.6 * contrast
    # the dark background away from the bars stays dark
    assert np.abs(fused[:24, :24] - background).max() < 0.05 * contrast
    if algorithm == "gradient":
        own_rendering = fusebench.fuse([ideal, ideal], "gradient")
        assert (np.abs(fused - own_rendering)[core] / contrast).mean() < 0.08


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_three_sources_keep_each_source_feature(algorithm):
    size, background, bright = 96, 20.0, 220.0
    positions = [(16, 16), (16, 64), (64, 40)]
    sources = []
    for row, col in positions:
        image = np.full((size, size), background)
        image[row : row + 12, col : col + 12] = bright
        sources.append(image)
    fused = fusebench.fuse(sources, algorithm)
    assert fused.shape == (size, size)
    averaged = background + (bright - background) / 3  # what a plain mean would give
    for row, col in positions:
        assert fused[row + 3 : row + 9, col + 3 : col + 9].min() > averaged + 40
    if algorithm in INVERTIBLE:
        np.testing.assert_allclose(
            fusebench.fuse([sources[0]] * 3, algorithm), sources[0], atol=1e-10
        )


def test_rolp_variants_select_differently_on_a_dark_detail():
    with_dark_square = np.full((64, 64), 200.0)
    with_dark_square[28:36, 28:36] = 50.0
    flat = np.full((64, 64), 200.0)
    rockinger = fusebench.fuse([with_dark_square, flat], "rolp")  # default variant
    toet = fusebench.fuse([with_dark_square, flat], "rolp:toet")
    # Rockinger's max |R| prefers the flat source's R ≈ 1 over the dark square's R < 1 and loses
    # the square; Toet's max |R − 1| keeps it.
    assert rockinger[30:34, 30:34].min() > 190.0
    assert np.abs(toet[30:34, 30:34] - 50.0).max() < 3.0
    np.testing.assert_array_equal(
        rockinger, fusebench.fuse([with_dark_square, flat], "rolp:rockinger")
    )


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_odd_non_square_sizes_fuse_to_the_source_size(algorithm):
    a, b = smooth_texture((37, 53), seed=1), smooth_texture((37, 53), seed=2)
    fused = fusebench.fuse([a, b], algorithm, levels=4)
    assert fused.shape == (37, 53)
    assert np.all(np.isfinite(fused))


@pytest.mark.parametrize("algorithm", ALGORITHMS)
@pytest.mark.parametrize("rule", ["salience-match", "consistency"])
def test_window_rules_run_and_change_the_result(algorithm, rule):
    a, b = smooth_texture((64, 80), seed=1), smooth_texture((64, 80), seed=2)
    by_rule = fusebench.fuse([a, b], algorithm, rule=rule)
    by_max_abs = fusebench.fuse([a, b], algorithm)
    assert by_rule.shape == (64, 80) and np.all(np.isfinite(by_rule))
    assert np.abs(by_rule - by_max_abs).max() > 1.0
    # both keep the sources' common content: the fused image correlates with their mean
    assert np.corrcoef(by_rule.ravel(), (a + b).ravel())[0, 1] > 0.85


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_base_rules_average_or_select_the_coarsest_level(algorithm):
    dark, bright = np.full((64, 64), 40.0), np.full((64, 64), 200.0)
    centre = (slice(16, 48), slice(16, 48))  # clear of the gradient's corner squares at 2 levels
    selected = fusebench.fuse([dark, bright], algorithm, levels=2, base_rule="max-abs")
    averaged = fusebench.fuse([dark, bright], algorithm, levels=2)
    # ε = 1e-6 in the ratio pyramids shifts flat images by a few 1e-6 grey levels
    np.testing.assert_allclose(selected[centre], 200.0, atol=1e-4)
    np.testing.assert_allclose(averaged[centre], 120.0, atol=1e-4)


def test_colour_and_grey_sources_fuse_through_the_api():
    visible = np.dstack([smooth_texture((48, 40), seed=channel) for channel in range(3)])
    infrared = smooth_texture((48, 40), seed=3)
    for algorithm in ALGORITHMS:
        fused = fusebench.fuse([visible, infrared], algorithm)
        assert fused.shape == (48, 40, 3)
        # the colour policy fuses the luminance with the grey source
        expected_y = fusebench.fuse([luminance(visible), infrared], algorithm)
        np.testing.assert_allclose(luminance(fused), expected_y, atol=1e-9)


# --- Errors -------------------------------------------------------------------------------------


def test_bad_parameters_give_clear_errors():
    image = np.zeros((64, 64))
    with pytest.raises(ParameterError, match="rule='sharpest' is not one of 'max-abs'"):
        fusebench.fuse([image, image], "laplacian", rule="sharpest")
    with pytest.raises(ParameterError, match="base_rule='median'"):
        fusebench.fuse([image, image], "gradient", base_rule="median")
    with pytest.raises(InputError, match="gradient: a 64×64 image is too small for 6 levels"):
        fusebench.fuse([image, image], "gradient", levels=6)
    with pytest.raises(ParameterError, match="levels=0 is not an integer from 1 to 16"):
        fusebench.fuse([image, image], "rolp", levels=0)
    # checked before 2**levels is formed: a huge depth fails at once instead of hanging
    with pytest.raises(ParameterError, match="levels=99999999999999999999999 is not an integer"):
        fusebench.fuse([image, image], "laplacian", levels=99999999999999999999999)
    with pytest.raises(UnknownNameError, match="unknown variant 'burt' of algorithm 'rolp'"):
        fusebench.fuse([image, image], "rolp:burt")
    with pytest.raises(ParameterError, match="fixed by the variant"):
        fusebench.fuse([image, image], "rolp:toet", select="ratio")


def test_direct_calls_validate_too():
    image = np.zeros((32, 32))
    with pytest.raises(ParameterError, match="unknown detail rule 'sharpest'"):
        pyramids.laplacian([image, image], rule="sharpest")
    with pytest.raises(InputError, match="too small for 5 levels"):
        pyramids.rolp([image, image], levels=5)
    with pytest.raises(FuseBenchError, match="select must be one of"):
        pyramids.rolp([image, image], select="contrast")


def test_registered_parameters_and_variants():
    listed = {(a["name"], a["variant"]): a for a in fusebench.list_algorithms()}
    for key in [
        ("laplacian", "default"),
        ("gradient", "default"),
        ("rolp", "rockinger"),
        ("rolp", "toet"),
    ]:
        assert listed[key]["params"] == {"levels": 4, "rule": "max-abs", "base_rule": "mean"}
    assert ALGORITHM_REGISTRY.default_variant("rolp") == "rockinger"


@pytest.mark.slow
def test_a_512_pair_fuses_quickly():
    a, b = smooth_texture((512, 512), seed=1), smooth_texture((512, 512), seed=2)
    fusebench.fuse([a[:64, :64], b[:64, :64]], "laplacian")  # warm the registry
    for algorithm in ALGORITHMS:
        start = time.perf_counter()
        fusebench.fuse([a, b], algorithm, levels=4)
        assert time.perf_counter() - start < 1.0, algorithm
