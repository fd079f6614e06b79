"""Generic ``folder`` dataset: pairing files across glob patterns, and reporting every problem."""

import re

import numpy as np
import pytest

import fusebench
from fusebench.datasets.folder import folder
from fusebench.errors import InputError, ParameterError
from fusebench.images import write_image

rng = np.random.default_rng(7)
SHAPE = (6, 8)


def grey(shape=SHAPE, top=255):
    return rng.integers(0, top + 1, shape).astype(float)


def colour(shape=SHAPE):
    return grey(shape + (3,))


def write_all(root, images):
    """Write ``{relative path: image}`` (8-bit, or 16-bit for values above 255) under ``root``."""
    for name, image in images.items():
        write_image(root / name, image, 65535 if image.max() > 255 else 255)
    return images


def assert_sources(sample, images, *paths):
    assert len(sample.sources) == len(paths)
    for array, path in zip(sample.sources, paths):
        np.testing.assert_array_equal(array, images[path])


def test_pairs_by_directory(tmp_path):
    images = write_all(
        tmp_path,
        {
            f"{band}/{key}.png": grey() if band == "ir" else colour()
            for band in ("ir", "vi")
            for key in ("0010", "0001", "0002")
        },
    )
    (tmp_path / "ir" / ".DS_Store").write_bytes(b"hidden files are not images")
    samples = list(folder(root=str(tmp_path), sources=("ir/*.png", "vi/*.png")))
    assert [s.id for s in samples] == ["0001", "0002", "0010"]
    for sample in samples:
        assert sample.source_names == ("ir", "vi")
        assert sample.reference is None and sample.data_range == 255
        assert_sources(sample, images, f"ir/{sample.id}.png", f"vi/{sample.id}.png")
        assert sample.sources[1].shape == SHAPE + (3,)  # colour kept as read
        assert sample.meta["source_files"] == (
            str(tmp_path / "ir" / f"{sample.id}.png"),
            str(tmp_path / "vi" / f"{sample.id}.png"),
        )


def test_pairs_by_suffix_in_one_folder_with_any_extension(tmp_path):
    images = write_all(
        tmp_path,
        {
            "lytro-01_A.png": grey(),
            "lytro-01_B.bmp": grey(),
            "deep_A.png": grey(top=65535),
            "deep_B.png": grey(top=65535),
        },
    )
    samples = list(folder(root=str(tmp_path), sources=("*_A.*", "*_B.*"), names=("near", "far")))
    assert [s.id for s in samples] == ["deep", "lytro-01"]
    assert [s.data_range for s in samples] == [65535, 255]
    assert samples[1].source_names == ("near", "far")
    assert_sources(samples[0], images, "deep_A.png", "deep_B.png")
    assert_sources(samples[1], images, "lytro-01_A.png", "lytro-01_B.bmp")


def test_three_sources_with_reference(tmp_path):
    images = write_all(
        tmp_path,
        {f"{role}/{key}.png": grey() for role in ("ir", "nir", "vi", "gt") for key in ("a", "b")},
    )
    samples = list(
        folder(
            root=str(tmp_path), sources=("ir/*.png", "nir/*.png", "vi/*.png"), reference="gt/*.png"
        )
    )
    assert [s.id for s in samples] == ["a", "b"]
    for sample in samples:
        assert sample.source_names == ("ir", "nir", "vi")
        assert_sources(sample, images, *(f"{role}/{sample.id}.png" for role in ("ir", "nir", "vi")))
        np.testing.assert_array_equal(sample.reference, images[f"gt/{sample.id}.png"])
        assert sample.meta["reference_file"] == str(tmp_path / "gt" / f"{sample.id}.png")


def test_keys_from_directories(tmp_path):
    images = write_all(
        tmp_path,
        {
            "lytro_01/lytro_01_A.png": grey(),
            "lytro_01/lytro_01_B.png": grey(),
            "day/ir/07.png": grey(),
            "day/vi/07.png": grey(),
            "s1/near.png": grey(),
            "s1/far.png": grey(),
        },
    )
    assert [s.id for s in folder(root=str(tmp_path), sources=("*/*_A.*", "*/*_B.*"))] == [
        "lytro_01"
    ]
    (sample,) = folder(root=str(tmp_path), sources=("*/ir/*.png", "*/vi/*.png"))
    assert sample.id == "day/07" and sample.source_names == ("source1", "source2")
    assert_sources(sample, images, "day/ir/07.png", "day/vi/07.png")
    (sample,) = folder(root=str(tmp_path), sources=("*/near.png", "*/far.png"))
    assert sample.id == "s1"


def test_order_and_values_are_deterministic(tmp_path):
    keys = ["b", "a10", "a2", "c"]
    write_all(tmp_path, {f"{band}/{key}.png": grey() for key in keys for band in ("x", "y")})
    first = list(folder(root=str(tmp_path), sources=("x/*.png", "y/*.png")))
    second = list(folder(root=str(tmp_path), sources=("x/*.png", "y/*.png")))
    assert [s.id for s in first] == [s.id for s in second] == sorted(keys)
    for a, b in zip(first, second):
        assert all(np.array_equal(x, y) for x, y in zip(a.sources, b.sources))


def test_every_problem_is_reported_in_one_error(tmp_path):
    write_all(
        tmp_path,
        {
            "ir/ok.png": grey(),
            "vi/ok.png": grey(),
            "gt/ok.png": grey(),
            "ir/lonely.png": grey(),
            "gt/lonely.png": grey(),  # no vi partner
            "ir/broken.png": grey(),
            "gt/broken.png": grey(),  # vi is garbage
            "ir/wide.png": grey(),
            "vi/wide.png": grey((6, 9)),
            "gt/wide.png": grey(),
            "ir/noref.png": grey(),
            "vi/noref.png": grey(),  # no ground truth
            "ir/deep.png": grey(top=65535),
            "vi/deep.png": grey(),
            "gt/deep.png": grey(),
        },
    )
    (tmp_path / "vi" / "broken.png").write_bytes(b"not a png at all")
    with pytest.raises(InputError) as info:
        list(folder(root=str(tmp_path), sources=("ir/*.png", "vi/*.png"), reference="gt/*.png"))
    message = str(info.value)
    assert "\n" not in message and message.startswith(f"folder {tmp_path}: 5 problems: ")
    problems = message.split(": ", 2)[2].split("; ")
    assert problems == [
        f"{tmp_path / 'vi' / 'broken.png'}: " + problems[0].split(": ", 1)[1],
        "data range mismatch in deep: ir/deep.png 65535, vi/deep.png 255, gt/deep.png 255",
        "missing partner: lonely has ir/lonely.png, gt/lonely.png but no match for vi/*.png",
        "missing reference: noref has ir/noref.png, vi/noref.png but no match for gt/*.png",
        "size mismatch in wide: ir/wide.png 6×8, vi/wide.png 6×9, gt/wide.png 6×8",
    ]
    assert "cannot read image" in problems[0]


def test_folder_level_problems(tmp_path):
    write_all(tmp_path, {"ir/a.png": grey(), "vi/a.png": grey(), "vi/a.bmp": grey()})
    with pytest.raises(InputError, match="does not exist"):
        list(folder(root=str(tmp_path / "nowhere"), sources=("ir/*.png", "vi/*.png")))
    with pytest.raises(InputError) as info:
        list(folder(root=str(tmp_path), sources=("ir/*.png", "vi/*.*", "tv/*.png")))
    assert str(info.value) == (
        f"folder {tmp_path}: 2 problems: ambiguous: a has vi/a.bmp, vi/a.png "
        "for vi/*.*; tv/*.png matches no file"
    )


@pytest.mark.parametrize(
    "params, message",
    [
        ({"sources": ("a/*.png", "b/*.png")}, "root is required"),
        ({"root": ".", "sources": ("a/*.png",)}, "two or more"),
        ({"root": ".", "sources": ("a/*.png", "b/*.png"), "names": ("x",)}, "1 names for 2"),
        (
            {"root": ".", "sources": ("a/x.png", "b/x.*")},
            "pattern 'a/x.png': needs a \\*.*pattern 'b/x.\\*': needs a \\*",
        ),
        (
            {"root": ".", "sources": ("a/*_*.png", "*x*/*.png")},
            "more than one.*directory '\\*x\\*'",
        ),
        ({"root": ".", "sources": ("**/*.png", "/b/*.png")}, "\\*\\*.*relative to root"),
    ],
)
def test_bad_parameters(params, message):
    with pytest.raises(ParameterError, match=message):
        list(folder(**params))


def test_loads_through_the_public_api(tmp_path):
    images = write_all(tmp_path, {"ir/1.png": grey(), "vi/1.png": colour()})
    (sample,) = fusebench.load_dataset(
        "folder", root=str(tmp_path), sources=("ir/*.png", "vi/*.png")
    )
    assert_sources(sample, images, "ir/1.png", "vi/1.png")
    # as the CLI and suite files pass it: one comma-separated string
    (again,) = fusebench.load_dataset("folder", root=str(tmp_path), sources="ir/*.png, vi/*.png")
    assert again.id == "1" and again.source_names == ("ir", "vi")
    (info,) = [d for d in fusebench.list_datasets() if d["name"] == "folder"]
    assert info["has_reference"] is False
    assert info["params"] == {"root": "", "sources": (), "reference": "", "mask": "", "names": ()}


@pytest.mark.slow
def test_reads_vifb_and_mfifb(shared_data):
    vifb = fusebench.load_dataset(
        "folder", root=str(shared_data / "VIFB"), sources=("IR/*.jpg", "VI/*.jpg")
    )
    names = sorted(path.stem for path in (shared_data / "VIFB" / "IR").glob("*.jpg"))
    assert [s.id for s in vifb] == names and len(names) == 21
    assert all(s.source_names == ("IR", "VI") and s.data_range == 255 for s in vifb)
    assert any(s.sources[1].ndim == 3 for s in vifb)  # visible is colour
    mfifb = fusebench.load_dataset(
        "folder", root=str(shared_data / "MFIFB"), sources=("*/*_A.*", "*/*_B.*")
    )
    folders = sorted(path.name for path in (shared_data / "MFIFB").iterdir() if path.is_dir())
    assert [s.id for s in mfifb] == folders
    assert {"lytro_01", "temple"} <= set(folders)  # JPEG and BMP pairs
    for sample in mfifb:
        assert sample.sources[0].shape[:2] == sample.sources[1].shape[:2]
        assert re.search(rf"{sample.id}_A\.\w+$", sample.meta["source_files"][0])


def test_masks_become_the_target_mask(tmp_path):
    truth = np.zeros(SHAPE)
    truth[2:4, 3:6] = 255
    write_all(
        tmp_path,
        {
            "ir/a.png": grey(),
            "vi/a.png": grey(),
            "mask/a.png": truth,
            "ir/b.png": grey(),
            "vi/b.png": grey(),
            "mask/b.png": truth[::-1],
        },
    )
    # a 16-bit mask with 8-bit sources is fine: only its size must agree
    write_image(tmp_path / "mask16" / "a.png", truth * 257, 65535)
    write_image(tmp_path / "mask16" / "b.png", truth[::-1] * 257, 65535)
    for pattern in ("mask/*.png", "mask16/*.png"):
        first, second = list(
            folder(root=str(tmp_path), sources=("ir/*.png", "vi/*.png"), mask=pattern)
        )
        np.testing.assert_array_equal(first.target_mask, truth > 0)
        np.testing.assert_array_equal(second.target_mask, truth[::-1] > 0)
        assert first.meta["mask_file"].endswith(pattern.replace("*", "a"))
        assert first.data_range == 255 and first.reference is None
    # the target metrics apply to such samples
    (sample, _) = list(
        folder(root=str(tmp_path), sources=("ir/*.png", "vi/*.png"), mask="mask/*.png")
    )
    value = fusebench.score(
        "target_contrast", sample.sources[0], target_mask=sample.target_mask, inner=0, outer=1
    )
    assert 0 <= value <= 1


def test_mask_problems_are_reported_together(tmp_path):
    truth = np.full(SHAPE, 255.0)
    write_all(
        tmp_path,
        {
            "ir/a.png": grey(),
            "vi/a.png": grey(),
            "mask/a.png": truth[:, :5],
            "ir/b.png": grey(),
            "vi/b.png": grey(),
        },
    )
    with pytest.raises(InputError) as error:
        list(folder(root=str(tmp_path), sources=("ir/*.png", "vi/*.png"), mask="mask/*.png"))
    message = str(error.value)
    assert "2 problems" in message
    assert "missing mask: b has ir/b.png, vi/b.png but no match for mask/*.png" in message
    assert "size mismatch in a: ir/a.png 6×8, mask/a.png 6×5" in message
