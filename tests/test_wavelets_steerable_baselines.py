"""Wavelet (dwt, sidwt), steerable pyramid and baseline fusion algorithms."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage
from scipy.signal import convolve2d

import fusebench
from fusebench.algorithms.baselines import pca_weights
from fusebench.color import luminance, rgb_to_ycbcr
from fusebench.errors import InputError, ParameterError

DARK, BRIGHT = 20.0, 220.0
EXACT = ["dwt", "sidwt", "average", "maximum", "pca", "select"]
MRA = ["dwt", "sidwt", "steerable", "steerable:frequency"]
ALL = MRA + ["average", "maximum", "pca", "select"]


def textured(shape, seed):
    """An 8-bit-like test image: smooth random texture plus a brighter rectangle."""
    rng = np.random.default_rng(seed)
    noise = ndimage.gaussian_filter(rng.normal(size=shape), 2.0)
    image = (noise - noise.min()) / (noise.max() - noise.min()) * 200 + 20
    image[shape[0] // 4 : shape[0] // 2, shape[1] // 3 : 2 * shape[1] // 3] += 30
    return np.round(image)


def bars_pair(size=64, start=28, stop=36):
    """A bright horizontal bar in A, a bright vertical bar in B, both on a dark background."""
    a = np.full((size, size), DARK)
    b = a.copy()
    a[start:stop, :] = BRIGHT
    b[:, start:stop] = BRIGHT
    return a, b


def psnr(x, y, peak=255.0):
    return 10 * np.log10(peak**2 / np.mean((x - y) ** 2))


# --- identical sources give back the source -------------------------------------------------


@pytest.mark.parametrize("algorithm", EXACT)
@pytest.mark.parametrize("shape", [(64, 80), (37, 53), (33, 32)])  # 32 = the 4-level minimum
def test_identical_sources_are_reconstructed_exactly(algorithm, shape):
    image = textured(shape, 1)
    fused = fusebench.fuse([image, image], algorithm)
    assert fused.shape == shape
    np.testing.assert_allclose(fused, image, rtol=0, atol=1e-10)


@pytest.mark.parametrize("wavelet", ["haar", "bior2.2", "sym5", "coif2"])
def test_dwt_identical_sources_any_wavelet(wavelet):
    image = textured((45, 70), 2)
    fused = fusebench.fuse([image, image], "dwt", wavelet=wavelet, levels=3)
    np.testing.assert_allclose(fused, image, rtol=0, atol=1e-10)


@pytest.mark.parametrize("algorithm", ["dwt", "sidwt", "steerable:frequency"])
@pytest.mark.parametrize("rule", ["max-abs", "salience-match", "consistency"])
@pytest.mark.parametrize("base_rule", ["mean", "max-abs"])
def test_identical_sources_every_rule(algorithm, rule, base_rule):
    image = textured((40, 48), 3)
    fused = fusebench.fuse([image, image], algorithm, rule=rule, base_rule=base_rule)
    atol = 0.01 if algorithm.startswith("steerable") else 1e-10
    np.testing.assert_allclose(fused, image, rtol=0, atol=atol)


@pytest.mark.parametrize("shape", [(64, 80), (37, 53)])
def test_steerable_spatial_reconstruction_accuracy(shape):
    # sp3 filters are approximately invertible: measured ≈ 50 dB, largest error ≈ 2.4–3.4 here.
    image = textured(shape, 1)
    fused = fusebench.fuse([image, image], "steerable")
    assert psnr(fused, image) >= 45
    assert np.abs(fused - image).max() < 6
    flat = np.full((40, 40), 100.0)
    np.testing.assert_allclose(fusebench.fuse([flat, flat], "steerable"), flat, rtol=2e-3)


@pytest.mark.parametrize("shape", [(64, 80), (37, 53)])
def test_steerable_frequency_is_near_perfect(shape):
    image = textured(shape, 1)
    fused = fusebench.fuse([image, image], "steerable:frequency")
    assert np.abs(fused - image).max() < 0.005
    assert psnr(fused, image) > 100


# --- shift invariance -------------------------------------------------------------------------


def _fuse_window(algorithm, pair, top, left, size):
    return fusebench.fuse([s[top : top + size, left : left + size] for s in pair], algorithm)


@pytest.mark.parametrize("shift", [(1, 0), (3, 5)])
def test_sidwt_is_shift_invariant_and_dwt_is_not(shift):
    pair = [textured((128, 128), 4), textured((128, 128), 5)]
    size, (dy, dx) = 96, shift
    start, stop = 16, 96 - 16 - max(dy, dx)  # ≥ 2^levels − 1 from both windows' borders
    differences = {}
    for algorithm in ("sidwt", "dwt"):
        reference = _fuse_window(algorithm, pair, 0, 0, size)
        moved = _fuse_window(algorithm, pair, dy, dx, size)
        # pixel (i, j) of the moved window is pixel (i + dy, j + dx) of the reference window
        expected = reference[start + dy : stop + dy, start + dx : stop + dx]
        differences[algorithm] = np.abs(moved[start:stop, start:stop] - expected).max()
    assert differences["sidwt"] < 1e-9
    assert differences["dwt"] > 1.0


# --- sidwt follows Rockinger's fuse_sih transform ---------------------------------------------


def _toolbox_filters(level):
    """The toolbox's zero-inserted Haar filters of ``level`` (1-based), for MATLAB-style conv."""
    lead = int(2 ** (level - 2))  # floor(2^(level−2)): 0 at level 1
    gap = 2 ** (level - 1) - 1
    trail = max(lead, 1)
    low = np.r_[np.zeros(lead), 0.5, np.zeros(gap), 0.5, np.zeros(trail)]
    high = np.r_[np.zeros(lead), 0.5, np.zeros(gap), -0.5, np.zeros(trail)]
    return low, high


def _mirror_conv(x, filt, axis):
    """Whole-sample mirror by len//2 along ``axis``, then 'valid' convolution (MATLAB es, conv2)."""
    half = len(filt) // 2
    widths = [(0, 0), (0, 0)]
    widths[axis] = (half, half)
    kernel = filt[None, :] if axis == 1 else filt[:, None]
    return convolve2d(np.pad(x, widths, mode="reflect"), kernel, mode="valid")


def toolbox_sih(a, b, levels):
    """Independent statement of fuse_sih's definition: max-abs details (ties → B), mean base."""

    def pick(x, y):
        return np.where(np.abs(x) > np.abs(y), x, y)

    details = []
    for level in range(1, levels + 1):
        low, high = _toolbox_filters(level)
        bands = []
        for image in (a, b):
            horizontal_high = _mirror_conv(image, high, 1)
            horizontal_low = _mirror_conv(image, low, 1)
            bands.append(
                [
                    _mirror_conv(horizontal_high, high, 0),
                    _mirror_conv(horizontal_high, low, 0),
                    _mirror_conv(horizontal_low, high, 0),
                    _mirror_conv(horizontal_low, low, 0),
                ]
            )
        details.append([pick(bands[0][i], bands[1][i]) for i in range(3)])
        a, b = bands[0][3], bands[1][3]
    approximation = (a + b) / 2
    for level in range(levels, 0, -1):
        low, high = (f[::-1] for f in _toolbox_filters(level))
        hh, hl, lh = details[level - 1]
        vertical_low = _mirror_conv(approximation, low, 0) + _mirror_conv(lh, high, 0)
        vertical_high = _mirror_conv(hl, low, 0) + _mirror_conv(hh, high, 0)
        approximation = _mirror_conv(vertical_low, low, 1) + _mirror_conv(vertical_high, high, 1)
    return approximation


@pytest.mark.parametrize("levels", [3, 4])
def test_sidwt_equals_rockinger_toolbox_in_the_interior(levels):
    a, b = textured((70, 64), 6), textured((70, 64), 7)
    toolbox = toolbox_sih(a, b, levels)
    ours = fusebench.fuse([a, b], "sidwt", levels=levels)
    interior = 2**levels - 1
    np.testing.assert_allclose(
        ours[interior:-interior, interior:-interior],
        toolbox[interior:-interior, interior:-interior],
        rtol=0,
        atol=1e-9,
    )
    # The toolbox mirrors each band, so it does not invert itself at the border; sidwt does.
    assert np.abs(toolbox_sih(a, a, levels) - a).max() > 1
    assert np.abs(fusebench.fuse([a, a], "sidwt", levels=levels) - a).max() < 1e-10


# --- baselines on hand-computed cases --------------------------------------------------------


def test_average_and_maximum_hand_computed():
    a = np.array([[0.0, 5.0], [-1.0, 6.0]])
    b = np.array([[2.0, 2.0], [-3.0, 7.0]])
    c = np.array([[4.0, -1.0], [2.0, 2.0]])
    np.testing.assert_array_equal(fusebench.fuse([a, b], "average"), [[1.0, 3.5], [-2.0, 6.5]])
    np.testing.assert_array_equal(fusebench.fuse([a, b], "maximum"), [[2.0, 5.0], [-1.0, 7.0]])
    np.testing.assert_array_equal(fusebench.fuse([a, b, c], "average"), [[2.0, 2.0], [-2 / 3, 5.0]])
    np.testing.assert_array_equal(fusebench.fuse([a, b, c], "maximum"), [[4.0, 5.0], [2.0, 7.0]])


def test_pca_principal_eigenvector_weights():
    x = np.array([[0.0, 1.0], [2.0, 3.0]])
    # cov(x, 2x + 10) ∝ [[1, 2], [2, 4]]: principal eigenvector (1, 2)/√5 → weights (1/3, 2/3)
    np.testing.assert_allclose(pca_weights([x, 2 * x + 10]), [1 / 3, 2 / 3], rtol=1e-12)
    np.testing.assert_allclose(fusebench.fuse([x, 2 * x + 10], "pca"), (5 * x + 20) / 3, rtol=1e-12)
    # uncorrelated, variances 9:1 → the principal axis is the first source alone
    a = 3 * np.array([[1.0, 1.0], [-1.0, -1.0]])
    b = np.array([[1.0, -1.0], [1.0, -1.0]])
    np.testing.assert_allclose(fusebench.fuse([a, b], "pca"), a, atol=1e-12)
    np.testing.assert_allclose(fusebench.fuse([b, a], "pca"), a, atol=1e-12)


def test_pca_sign_and_degenerate_cases():
    x = np.array([[0.0, 1.0], [2.0, 3.0]])
    # anti-correlated: eigenvector (1, −1)/√2 has mixed signs; magnitudes give equal weights
    np.testing.assert_allclose(pca_weights([x, 10 - x]), [0.5, 0.5], rtol=1e-12)
    np.testing.assert_allclose(fusebench.fuse([x, 10 - x], "pca"), np.full((2, 2), 5.0), rtol=1e-12)
    # constant sources: no principal direction → equal weights
    three, seven = np.full((3, 4), 3.0), np.full((3, 4), 7.0)
    np.testing.assert_array_equal(fusebench.fuse([three, seven], "pca"), np.full((3, 4), 5.0))
    # one constant source gets no weight
    np.testing.assert_allclose(pca_weights([x, np.full((2, 2), 9.0)]), [1.0, 0.0], atol=1e-12)
    # uncorrelated, equal variance: a tie → equal weights
    a = np.array([[1.0, 1.0], [-1.0, -1.0]])
    b = np.array([[1.0, -1.0], [1.0, -1.0]])
    np.testing.assert_array_equal(pca_weights([a, b]), [0.5, 0.5])
    # three sources: cov(x, x, 2x) principal eigenvector ∝ (1, 1, 2)
    np.testing.assert_allclose(pca_weights([x, x, 2 * x]), [0.25, 0.25, 0.5], rtol=1e-12)


def test_select_copies_the_chosen_source():
    a, b = textured((20, 30), 8), textured((20, 30), 9)
    fused = fusebench.fuse([a, b], "select", index=1)
    np.testing.assert_array_equal(fused, b)
    assert not np.shares_memory(fused, b)
    np.testing.assert_array_equal(fusebench.fuse([a, b], "select"), a)
    np.testing.assert_array_equal(fusebench.fuse([a, b, a + 1], "select", index="2"), a + 1)


# --- bars pair --------------------------------------------------------------------------------


@pytest.mark.parametrize("algorithm", MRA + ["maximum"])
def test_bars_pair_keeps_both_bars(algorithm):
    a, b = bars_pair()
    fused = fusebench.fuse([a, b], algorithm)
    horizontal_bar, vertical_bar = fused[28:36, 4:24], fused[4:24, 28:36]
    background = np.median(fused[4:24, 4:24])
    for bar in (horizontal_bar, vertical_bar):
        # max-abs details keep the bars well above what plain averaging gives, (DARK + BRIGHT)/2
        assert bar.min() > (DARK + BRIGHT) / 2
        assert bar.mean() - background > 0.7 * (BRIGHT - DARK)
    # the background stays dark (the averaged base and max-abs details undershoot it a little)
    assert abs(background - DARK) < 25


@pytest.mark.parametrize("algorithm", ["average", "pca"])
def test_bars_pair_linear_baselines_halve_both_bars(algorithm):
    a, b = bars_pair()
    fused = fusebench.fuse([a, b], algorithm)
    np.testing.assert_allclose(fused[28:36, :28], (DARK + BRIGHT) / 2)
    np.testing.assert_allclose(fused[:28, 28:36], (DARK + BRIGHT) / 2)
    np.testing.assert_allclose(fused[28:36, 28:36], BRIGHT)
    np.testing.assert_allclose(fused[:28, :28], DARK)


# --- three sources, odd and non-square sizes --------------------------------------------------


@pytest.mark.parametrize("algorithm", ALL)
@pytest.mark.parametrize("shape", [(37, 53), (53, 37)])
def test_three_sources_odd_sizes(algorithm, shape):
    rows, cols = shape
    sources = [np.full(shape, DARK) for _ in range(3)]
    sources[0][rows // 2 - 3 : rows // 2 + 3, :] = BRIGHT  # horizontal bar
    sources[1][:, cols // 2 - 3 : cols // 2 + 3] = BRIGHT  # vertical bar
    sources[2][2:10, 2:10] = BRIGHT  # corner square
    fused = fusebench.fuse(sources, algorithm)
    assert fused.shape == shape and np.all(np.isfinite(fused))
    bar_h = fused[rows // 2 - 1 : rows // 2 + 1, cols // 4 - 2 : cols // 4 + 2].mean()
    bar_v = fused[rows // 4 - 2 : rows // 4 + 2, cols // 2 - 1 : cols // 2 + 1].mean()
    square = fused[4:8, 4:8].mean()
    if algorithm == "select":
        assert bar_h == BRIGHT and bar_v == DARK and square == DARK
    elif algorithm == "average":
        np.testing.assert_allclose([bar_h, bar_v, square], DARK + (BRIGHT - DARK) / 3, rtol=1e-12)
    elif algorithm == "pca":
        weights = pca_weights(sources)
        assert np.all(weights >= 0) and weights.sum() == pytest.approx(1)
        np.testing.assert_allclose(
            [bar_h, bar_v, square], DARK + weights * (BRIGHT - DARK), rtol=1e-12
        )
    else:  # every feature of every source stays brighter than the 3-source average gives
        assert min(bar_h, bar_v, square) > DARK + 0.4 * (BRIGHT - DARK)
        assert max(bar_h, bar_v) > DARK + 0.5 * (BRIGHT - DARK)


def test_three_identical_sources_mra():
    image = textured((37, 53), 10)
    for algorithm in ("dwt", "sidwt"):
        np.testing.assert_allclose(
            fusebench.fuse([image] * 3, algorithm), image, rtol=0, atol=1e-10
        )
    assert psnr(fusebench.fuse([image] * 3, "steerable"), image) > 45


# --- colour through fusebench.fuse ------------------------------------------------------------


@pytest.mark.parametrize("algorithm", ["sidwt", "dwt", "steerable", "pca", "maximum"])
def test_colour_and_grey_sources(algorithm):
    rng = np.random.default_rng(11)
    colour = np.clip(
        np.stack([textured((40, 45), s) for s in (12, 13, 14)], axis=-1)
        + rng.normal(0, 5, (40, 45, 3)),
        0,
        255,
    )
    grey = textured((40, 45), 15)
    fused = fusebench.fuse([colour, grey], algorithm)
    assert fused.shape == (40, 45, 3)
    expected_y = fusebench.fuse([luminance(colour), grey], algorithm)
    np.testing.assert_allclose(luminance(fused), expected_y, atol=1e-9)
    np.testing.assert_allclose(
        rgb_to_ycbcr(fused)[..., 1:], rgb_to_ycbcr(colour)[..., 1:], atol=1e-9
    )
    grey_only = fusebench.fuse([grey, luminance(colour)], algorithm)
    assert grey_only.shape == (40, 45)


# --- errors -----------------------------------------------------------------------------------


@pytest.mark.parametrize("wavelet", ["db99", "nonsense", "morl"])
def test_dwt_unknown_wavelet(wavelet):
    image = textured((64, 64), 1)
    with pytest.raises(ParameterError, match=rf"wavelet '{wavelet}'.*discrete"):
        fusebench.fuse([image, image], "dwt", wavelet=wavelet)


@pytest.mark.parametrize("algorithm", MRA)
def test_too_many_levels(algorithm):
    image = textured((40, 70), 1)
    with pytest.raises(InputError, match=r"40×70 image is too small for 5 levels"):
        fusebench.fuse([image, image], algorithm, levels=5)
    with pytest.raises(ParameterError, match="levels=0 is not an integer from 1 to 16"):
        fusebench.fuse([image, image], algorithm, levels=0)


@pytest.mark.parametrize("algorithm", MRA)
def test_unknown_rule(algorithm):
    image = textured((40, 40), 1)
    with pytest.raises(ParameterError, match="rule='median' is not one of"):
        fusebench.fuse([image, image], algorithm, rule="median")
    with pytest.raises(ParameterError, match="base_rule='median' is not one of"):
        fusebench.fuse([image, image], algorithm, base_rule="median")


@pytest.mark.parametrize(
    "index, message",
    [
        (2, r"select: index must be an integer from 0 to 1 \(one of the 2 sources\), got 2"),
        # no index of any sample: refused by its declared range, before the sources are seen
        (-1, r"index=-1 is not an integer from 0 to 255"),
        (1.5, r"index=1.5 is not an integer from 0 to 255"),
        (True, r"index=True is not an integer from 0 to 255"),
    ],
)
def test_select_bad_index(index, message):
    image = textured((8, 8), 1)
    with pytest.raises(ParameterError, match=message):
        fusebench.fuse([image, image], "select", index=index)


def test_steerable_transform_is_chosen_by_variant():
    image = textured((40, 40), 1)
    with pytest.raises(ParameterError, match="fixed by the variant"):
        fusebench.fuse([image, image], "steerable:frequency", transform="spatial")
    variants = {
        a["variant"]: a["params"] for a in fusebench.list_algorithms() if a["name"] == "steerable"
    }
    assert list(variants) == ["spatial", "frequency"]
    assert variants["spatial"] == {"levels": 4, "rule": "max-abs", "base_rule": "mean"}
