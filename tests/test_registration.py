"""IR/EO registration (docs/applications.md) on the generated ``video`` set and TNO FEL frames."""

import numpy as np
import pytest
from scipy import ndimage
from skimage import io

from fusebench import load_dataset
from fusebench.applications.registration import align_pair, changed_region, head_top, register, warp
from fusebench.datasets.bundled import bundled_image
from fusebench.datasets.video import video, video_sequence
from fusebench.errors import InputError
from fusebench.metrics.information import mutual_information

pytestmark = pytest.mark.slow  # subprocesses, real data or whole runs

TRANSFORMS = [(1.1, 4.0, -3.0), (0.95, -5.0, 2.5), (1.2, -8.0, 6.0)]


@pytest.fixture(scope="module", params=TRANSFORMS, ids=lambda t: "k{}_dx{}_dy{}".format(*t))
def registered(request):
    ir, eo, truth = video_sequence(12, 128, *request.param, seed=1)
    return ir, eo, truth, register(ir, eo)


def test_recovers_known_transform(registered):
    _, _, (scale, dx, dy), result = registered
    assert abs(result.scale / scale - 1) < 0.01
    assert abs(result.dx - dx) < 1.0 and abs(result.dy - dy) < 1.0
    assert result.rotation == 0.0
    # the head-top least squares alone is already close (measured: ≤ 1.2 % and ≤ 0.7 px)
    ls_scale, ls_dx, ls_dy = result.least_squares
    assert abs(ls_scale / scale - 1) < 0.02
    assert abs(ls_dx - dx) < 1.5 and abs(ls_dy - dy) < 1.5


def test_per_frame_entries(registered):
    ir, _, _, result = registered
    assert [entry["frame"] for entry in result.per_frame] == list(range(1, len(ir)))
    estimates = [entry["estimate"] for entry in result.per_frame if entry["estimate"]]
    assert len(estimates) >= len(ir) // 2
    assert all(len(entry["residual"]) == 2 for entry in result.per_frame if entry["residual"])


def test_warped_frames_align(registered):
    ir, eo, _, result = registered
    assert len(result.warped) == len(ir)
    for ir_frame, eo_frame, warped in list(zip(ir, eo, result.warped))[::4]:
        inside = np.isfinite(warped)
        aligned = abs(np.corrcoef(ir_frame[inside], warped[inside])[0, 1])
        raw = abs(np.corrcoef(ir_frame.ravel(), eo_frame.ravel())[0, 1])
        assert aligned > raw + 0.1
        assert mutual_information(ir_frame[inside], warped[inside], 255.0) > mutual_information(
            ir_frame[inside], eo_frame[inside], 255.0
        )


def test_warp_identity_and_shift():
    image = np.arange(64.0).reshape(8, 8)
    assert np.allclose(warp(image, 1.0, 0.0, 0.0, (8, 8)), image)
    shifted = warp(image, 1.0, 2.0, 1.0, (8, 8))  # x_IR = x_EO + 2, y_IR = y_EO + 1
    assert np.allclose(shifted[1:, 2:], image[:-1, :-2])
    assert np.isnan(shifted[0]).all() and np.isnan(shifted[:, :2]).all()


def test_video_dataset_samples():
    samples = list(video(frames=3, size=64))
    assert [s.id for s in samples] == ["frame00", "frame01", "frame02"]
    assert samples[1].meta == {"transform": (1.1, 4.0, -3.0), "frame": 1}
    assert samples[0].source_names == ("visible", "infrared")
    assert samples[0].sources[0].shape == (64, 64)


@pytest.mark.parametrize(
    "ir, eo, message",
    [
        ([np.zeros((8, 8))] * 3, [np.zeros((8, 8))] * 2, "3 IR frames but 2 EO"),
        ([np.zeros((8, 8))], [np.zeros((8, 8))], "at least 2 frames"),
        ([np.zeros((8, 8, 3))] * 2, [np.zeros((8, 8))] * 2, "not 2-D"),
        ([np.zeros((8, 8)), np.zeros((9, 8))], [np.zeros((8, 8))] * 2, "has shape"),
    ],
)
def test_bad_inputs(ir, eo, message):
    with pytest.raises(InputError, match=message):
        register(ir, eo)


def test_static_scene_has_no_head_top():
    frames = [np.full((32, 32), 100.0)] * 3
    with pytest.raises(InputError, match="head-tops"):
        register(frames, frames)


def test_robust_options_on_generated_video():
    ir, eo, (scale, dx, dy) = video_sequence(12, 128, 1.1, 4.0, -3.0, seed=1)
    result = register(ir, eo, smoothing=1.0, largest=True, levels=3)
    assert abs(result.scale / scale - 1) < 0.01
    assert abs(result.dx - dx) < 1.0 and abs(result.dy - dy) < 1.0


def test_smoothed_change_mask_ignores_noise():
    rng = np.random.default_rng(0)
    frames = []
    for left in (20, 24):
        frame = np.full((64, 64), 100.0)
        frame[30:50, left : left + 8] = 160.0
        frames.append(frame + 6.0 * rng.standard_normal(frame.shape))
    # noise of 6 grey levels puts SSIM below 0.6 over most of a flat frame
    assert changed_region(*frames, 255.0).mean() > 0.5
    region = changed_region(*frames, 255.0, smoothing=1.5, largest=True)
    blobs = np.zeros(region.shape, bool)
    blobs[30:50, 20:32] = True
    # SSIM's 7×7 window and the blur spread the change by a few pixels
    assert region.any() and not (region & ~ndimage.binary_dilation(blobs, iterations=5)).any()
    x, y = head_top(region)
    assert 25 <= y <= 31 and 16 <= x <= 36


def _two_band_pair(truth, moving_shape=(128, 128), size=128, margin=24, seed=0):
    """A camera crop (fixed) and a second band of the scene seen through ``truth``.

    The second band is an inverted, contrast-compressed, shaded and noisy rendering of the scene
    (a multimodal pair: MI, not correlation, relates the two), sampled so that
    x_fixed = k·x_moving + Δ.
    """
    scale, dx, dy = truth
    rng = np.random.default_rng(seed)
    scene = bundled_image("camera")[
        96 - margin : 96 + size + margin, 160 - margin : 160 + size + margin
    ].astype(np.float64)
    shading = ndimage.gaussian_filter(rng.standard_normal(scene.shape), size / 8)
    other = np.clip(
        230.0 - 0.6 * scene + 400.0 * shading + 3.0 * rng.standard_normal(scene.shape), 0.0, 255.0
    )
    fixed = scene[margin:-margin, margin:-margin] + 2.0 * rng.standard_normal((size, size))
    moving = warp(other, 1 / scale, -(dx + margin) / scale, -(dy + margin) / scale, moving_shape)
    return fixed, moving


@pytest.mark.parametrize(
    "truth, moving_shape",
    [
        ((1.02, 3.0, -2.0), (128, 128)),
        ((0.97, -6.0, 5.0), (136, 120)),
        ((1.05, 8.0, -7.0), (128, 128)),
    ],
)
def test_align_pair_recovers_known_transform(truth, moving_shape):
    fixed, moving = _two_band_pair(truth, moving_shape)
    result = align_pair(fixed, moving)
    scale, dx, dy = truth
    # measured: within 0.06 % and 0.06 px (measure="mi": 0.22 % and 0.18 px)
    assert abs(result.scale / scale - 1) < 0.01
    assert abs(result.dx - dx) < 1.0 and abs(result.dy - dy) < 1.0
    assert result.rotation == 0.0 and result.least_squares == (1.0, 0.0, 0.0)
    assert result.per_frame == [] and len(result.warped) == 1
    (warped,) = result.warped
    assert warped.shape == fixed.shape
    expected = warp(moving, *truth, fixed.shape)
    inside = np.isfinite(warped) & np.isfinite(expected)
    assert inside.mean() > 0.8 and np.isnan(warped[~np.isfinite(expected)]).mean() > 0.5
    assert np.abs(warped[inside] - expected[inside]).mean() < 3.0


def test_align_pair_keeps_identity():
    fixed, moving = _two_band_pair((1.0, 0.0, 0.0))
    result = align_pair(fixed, moving)
    corners = np.array([[0.0, 0.0], [127.0, 0.0], [0.0, 127.0], [127.0, 127.0]])
    moved = result.scale * corners + [result.dx, result.dy] - corners
    assert np.abs(moved).max() < 0.5


@pytest.mark.parametrize(
    "fixed, moving, message",
    [
        (np.full((16, 16), np.nan), np.zeros((16, 16)), "fixed holds NaN"),
        (np.zeros((16, 16)), np.zeros(16), "moving is 1-D"),
        (np.zeros((16, 16, 3)), np.zeros((16, 16)), "fixed is 3-D"),
        ("image", np.zeros((16, 16)), "fixed must be a 2-D array"),
    ],
)
def test_align_pair_bad_inputs(fixed, moving, message):
    with pytest.raises(InputError, match=message):
        align_pair(fixed, moving)


def test_align_pair_on_mostly_flat_images():
    # the median gradient is 0 on such images; the measure's softening must not divide by it
    fixed, moving = np.zeros((96, 96)), np.full((96, 96), 255.0)
    fixed[30:60, 40:70], moving[32:62, 37:67] = 200.0, 55.0  # x_fixed = x_moving + 3, y − 2
    fixed[65:80, 20:35], moving[67:82, 17:32] = 120.0, 135.0
    result = align_pair(fixed, moving)
    # measured: scale 1.009, the centre moved by (3.06, −2.14) px (measure="mi": 1.031); with no
    # noise at all every Gaussian-derivative tail above ε counts as an edge, so the scale is loose
    centre = result.scale * 47.5 + np.array([result.dx, result.dy]) - 47.5
    assert abs(result.scale - 1) < 0.015 and np.abs(centre - [3.0, -2.0]).max() < 0.5


def test_unknown_measure():
    with pytest.raises(InputError, match="measure must be 'mi' or 'gradient'"):
        align_pair(np.zeros((16, 16)), np.zeros((16, 16)), measure="ncc")


# TNO FEL sequences (../shared/data). What they show, measured:
# * frame 0 of each sequence is shifted by 10 rows against frame 1 (the tests start at frame 1);
#   Duine's IR frames jump by 1–2 rows in 6 of 22 frames, Nato's visual frames alternate by 2
#   rows, and the Tree cameras pan after frame 9;
# * the pairs themselves are not registered to a pixel: MI (and the correlation of gradient
#   magnitudes) prefers the visual frame moved by about (−5, −1.5) px on Nato and by 2–8 px on
#   Tree (the visual person's legs stand 5–7 px right of the IR ones);
# * the intensified visual camera shows the person's legs but hardly the head, so the visual
#   "head-top" lies 5–32 px below the IR one; and the whole-frame MI is flat (within 0.5 % of
#   its maximum over k = 0.99…1.03 and ±1.5 px) and, on one pair, prefers scales 0.94–1.05;
#   the normalised gradient field (align_pair's default measure) is not fooled that way.
# So the acceptance check (known transform recovered to 1 % / 1 px) fails on TNO; the two
# tests marked xfail state it, the others pin down why.
FEL = ("TNO", "FEL_images")


def _fel(shared_data, sequence, first=1, count=None):
    """(IR frames, visual frames) of one FEL sequence, float64, from frame ``first``."""
    root = shared_data.joinpath(*FEL, sequence)
    if not root.is_dir():
        pytest.skip(f"TNO {sequence} not present")
    end = None if count is None else first + count
    thermal = sorted((root / "thermal").glob("*i.bmp"))[first:end]
    ir = [io.imread(path).astype(np.float64) for path in thermal]
    visual = [
        io.imread(root / "visual" / (path.stem[:-1] + "v.bmp")).astype(np.float64)
        for path in thermal
    ]
    return ir, visual


def _misregistered(ir, visual, truth, margin=20):
    """IR frames cropped by ``margin``, visual frames resampled so that x_IR = k·x_EO + Δ."""
    scale, dx, dy = truth
    shape = (ir[0].shape[0] - 2 * margin, ir[0].shape[1] - 2 * margin)
    # EO(x) = visual(k·x + Δ + margin), i.e. the inverse map written as a warp
    return (
        [frame[margin:-margin, margin:-margin] for frame in ir],
        [
            warp(frame, 1 / scale, -(dx + margin) / scale, -(dy + margin) / scale, shape)
            for frame in visual
        ],
    )


def _person_boxes(frames):
    """Per frame, (top, bottom, left, right) of the largest blob off the temporal median."""
    background = np.median(frames, axis=0)
    boxes = []
    for frame in frames:
        difference = ndimage.gaussian_filter(frame - background, 1.0)
        noise = 1.4826 * np.median(np.abs(difference - np.median(difference)))
        blobs = ndimage.binary_opening(np.abs(difference) > 5 * noise, np.ones((3, 3), bool))
        labels, _ = ndimage.label(blobs)
        rows, columns = ndimage.find_objects(labels)[np.argmax(np.bincount(labels.ravel())[1:])]
        boxes.append((rows.start, rows.stop, columns.start, columns.stop))
    return boxes


def test_tno_change_mask_finds_the_ir_person_only_when_smoothed(shared_data):
    ir, visual = _fel(shared_data, "Duine_sequence")
    # the IR person is the warmest thing in the scene: its blob off the median is the person
    boxes = _person_boxes(ir)

    def on_person(frames, **options):
        heads = [
            head_top(changed_region(a, b, 255.0, **options)) for a, b in zip(frames, frames[1:])
        ]
        found = []
        for (top0, bottom0, left0, right0), (top1, bottom1, left1, right1), head in zip(
            boxes, boxes[1:], heads
        ):
            found.append(
                head
                if head is not None
                and min(left0, left1) - 5 <= head[0] <= max(right0, right1) + 5
                and min(top0, top1) - 5 <= head[1] <= max(bottom0, bottom1)
                else None
            )
        return found

    # The default mask (SSIM < 0.6 on raw frames) flags sensor noise all over: measured 1 of 21
    assert sum(head is not None for head in on_person(ir)) <= 3
    robust = {"smoothing": 1.0, "largest": True}
    ir_heads, visual_heads = on_person(ir, **robust), on_person(visual, **robust)
    assert sum(head is not None for head in ir_heads) >= 18  # measured 20 of 21
    # where the visual head-top is on the person too (15 of 21) it is 5–32 px lower: the
    # intensified camera hardly shows the head
    lower = [v[1] - i[1] for i, v in zip(ir_heads, visual_heads) if i and v]
    assert len(lower) >= 10 and min(lower) >= 4


def test_tno_pairs_are_themselves_misregistered(shared_data):
    ir, visual = _fel(shared_data, "Nato_camp_sequence", first=10, count=1)
    result = align_pair(ir[0], visual[0])
    # measured: scale 1.010, dx −5.9, dy −1.7 (frame 20: 1.009, −6.0, −1.3; with measure="mi"
    # 0.998, −5.3, −1.6)
    assert abs(result.scale - 1) < 0.015 and result.dx < -3.0


@pytest.mark.xfail(
    strict=True,
    raises=(InputError, AssertionError),
    reason="FEL visual frames hardly show the head: the head-tops do not "
    "correspond (least squares scale < 0 on Duine)",
)
def test_tno_register_recovers_known_transform(shared_data):
    truth = (1.05, 3.0, -2.0)
    ir, eo = _misregistered(*_fel(shared_data, "Duine_sequence"), truth)
    result = register(ir, eo, smoothing=1.0, largest=True)
    assert abs(result.scale / truth[0] - 1) < 0.01
    assert abs(result.dx - truth[1]) < 1.0 and abs(result.dy - truth[2]) < 1.0


@pytest.mark.xfail(
    strict=True,
    raises=AssertionError,
    reason="the FEL pair is itself misregistered by about (−5, −1.5) px "
    "(measured error +1.0 %, −5.7 px, −1.9 px)",
)
def test_tno_align_pair_recovers_known_transform(shared_data):
    truth = (1.02, 3.0, -2.0)
    (ir,), (eo,) = _misregistered(
        *_fel(shared_data, "Nato_camp_sequence", first=10, count=1), truth
    )
    result = align_pair(ir, eo)
    assert abs(result.scale / truth[0] - 1) < 0.01
    assert abs(result.dx - truth[1]) < 1.0 and abs(result.dy - truth[2]) < 1.0


def _error_on_top_of_the_pairs_own(ir, visual, truth, **options):
    """The pairs' own registration T0 and the error of registering them misregistered by T.

    Both registrations: whole-frame similarity pooled over the frames, coarse to fine from the
    identity (the head-tops do not correspond on FEL). The error is against T ∘ T0, i.e.
    x_IR = k0·(k·x + Δ) + Δ0 in the cropped frames' coordinates: (relative scale error, dx, dy).
    """
    own = register(
        *_misregistered(ir, visual, (1.0, 0.0, 0.0)), initial=(1.0, 0.0, 0.0), levels=3, **options
    )
    found = register(
        *_misregistered(ir, visual, truth), initial=(1.0, 0.0, 0.0), levels=3, **options
    )
    expected = (own.scale * truth[0], own.scale * truth[1] + own.dx, own.scale * truth[2] + own.dy)
    return own, (found.scale / expected[0] - 1, found.dx - expected[1], found.dy - expected[2])


def test_tno_known_misregistration_is_recovered_on_top_of_the_pairs_own(shared_data):
    """The acceptance check where the data allows it: a Nato pair sequence misregistered by a
    known transform T is registered to T ∘ T0, T0 being the same method's registration of the
    unmodified frames (the pairs' own offset, about (−6, −2) px): within 1 % and 1 px.

    Measured with MI, 3 frames: −0.02 %, −0.10 px, −0.08 px; with 6 frames and
    T = (0.97, −4, 2.5): −0.40 %, −0.34 px, 0.12 px. On Tree (18 frames) 0.50 %, −0.65 px,
    −1.05 px; on Duine MI fails (next test).
    """
    ir, visual = _fel(shared_data, "Nato_camp_sequence", first=10, count=3)
    own, (scale, dx, dy) = _error_on_top_of_the_pairs_own(ir, visual, (1.05, 3.0, -2.0))
    assert abs(scale) < 0.01 and abs(dx) < 1.0 and abs(dy) < 1.0
    assert own.dx < -3.0  # the pairs' own offset is real, so the literal check cannot hold


def test_tno_duine_is_recovered_with_the_gradient_measure(shared_data):
    """Duine as Nato above, but with ``measure="gradient"``: pooled MI from the identity ends
    −5.6 %, −22.5 px, +4.3 px off T ∘ T0 (22 frames), its coarse levels rating a wrong transform
    above the right one. Measured with the gradient measure, 2 frames: −0.03 %, 0.14 px, 0.03 px
    (T0 = (1.010, −2.7, −1.7)); 3 frames: −0.07 %, 0.11 px, 0.01 px; 22 frames: −0.17 %,
    0.42 px, 0.06 px; Nato (3 frames) and Tree (18 frames) within 0.10 % and 0.20 px too.
    """
    ir, visual = _fel(shared_data, "Duine_sequence", count=2)
    own, (scale, dx, dy) = _error_on_top_of_the_pairs_own(
        ir, visual, (1.05, 3.0, -2.0), measure="gradient"
    )
    assert abs(scale) < 0.01 and abs(dx) < 1.0 and abs(dy) < 1.0
    assert abs(own.scale - 1) < 0.02 and abs(own.dx) < 5.0 and abs(own.dy) < 5.0


def test_tno_thesis_night_vision_pairs_stay_nearly_registered(shared_data):
    """``align_pair`` (as the suite option ``register = true`` runs it) on the thesis'
    night-vision pairs, which TNO registered up to a few pixels.

    Measured (scale, dx, dy; largest corner displacement): Duine 7404 1.000, −0.2, 0.5 (0.5 px);
    Tree 4906 0.988, 4.3, 2.9 (5.2 px); Tree 4917 0.989, 3.8, 3.0 (4.8 px). With
    ``measure="mi"``: 1.045, 0.938 and 0.996, up to 19 px. The Tree pairs' scale is 1.1–1.2 %
    off 1 on one pair and 1.2 % pooled over the Tree sequence (18 frames; MI pooled: 2.7 %), so
    it looks like the data's: the bound on the scale is 1.5 %, not 1 %.
    """
    if not shared_data.joinpath(*FEL).is_dir():
        pytest.skip("TNO FEL images not present")
    samples = list(
        load_dataset(
            "tno",
            root=shared_data / "TNO",
            systems=("FEL",),
            sequences=("Duine", "Tree"),
            frames=(7404, 4906, 4917),
        )
    )
    assert [sample.id for sample in samples] == ["FEL/Duine/7404", "FEL/Tree/4906", "FEL/Tree/4917"]
    for sample in samples:
        visual, thermal = sample.sources
        result = align_pair(visual, thermal, data_range=sample.data_range)
        rows, columns = visual.shape
        corners = np.array(
            [[0.0, 0.0], [columns - 1, 0.0], [0.0, rows - 1], [columns - 1, rows - 1]]
        )
        moved = result.scale * corners + [result.dx, result.dy] - corners
        assert abs(result.scale - 1) < 0.015, sample.id
        assert np.hypot(*moved.T).max() < 10.0, sample.id
