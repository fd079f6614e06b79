"""MEFB's layout: case-insensitive names, files decoded by content, LZW TIFFs, its fused images."""

import io
from pathlib import Path

import numpy as np
import pytest
import tifffile
from PIL import Image

import fusebench
from fusebench.datasets.results import find_results, parse_pattern


def colour(seed, shape=(12, 16)):
    return np.random.default_rng(seed).integers(0, 256, (*shape, 3), dtype=np.uint8)


def test_files_are_decoded_by_content_not_by_suffix(tmp_path):
    image = colour(1)
    buffer = io.BytesIO()
    Image.fromarray(image).save(buffer, format="PNG")
    (tmp_path / "really_png.jpg").write_bytes(buffer.getvalue())
    buffer = io.BytesIO()
    Image.fromarray(image).save(buffer, format="JPEG", quality=95)
    (tmp_path / "really_jpeg.png").write_bytes(buffer.getvalue())
    (tmp_path / "proper.jpg").write_bytes(buffer.getvalue())
    assert np.array_equal(fusebench.read_image(tmp_path / "really_png.jpg")[0], image)
    as_jpeg = fusebench.read_image(tmp_path / "proper.jpg")[0]
    assert np.array_equal(fusebench.read_image(tmp_path / "really_jpeg.png")[0], as_jpeg)
    assert not np.array_equal(as_jpeg, image)  # it was lossy: the JPEG decoder read it


@pytest.mark.parametrize("compression", ["lzw", "packbits", "deflate"])
def test_compressed_tiffs_read(tmp_path, compression):
    image = colour(2)
    tifffile.imwrite(tmp_path / "x.tif", image, compression=compression)
    read, data_range = fusebench.read_image(tmp_path / "x.tif")
    assert data_range == 255 and np.array_equal(read, image)


def write_pair(folder: Path, name: str, suffix: str, seed: int) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    for letter, offset in (("A", 0), ("B", 1)):
        Image.fromarray(colour(seed + offset)).save(folder / f"{name}_{letter}{suffix}")
    Image.fromarray(colour(seed + 9)).save(folder / f"exposure{seed}.jpg")  # not part of the pair


def test_mefb_names_pairs_as_their_files_whatever_the_folder_case(tmp_path):
    write_pair(tmp_path / "input" / "garage", "Garage", ".png", 1)
    write_pair(tmp_path / "input" / "LivingRoom", "LivingRoom", ".PNG", 3)
    samples = fusebench.load_dataset("mefb", root=str(tmp_path))  # a checkout: reads input/
    assert [s.id for s in samples] == ["Garage", "LivingRoom"]
    assert samples[0].source_names == ("A", "B")
    assert np.array_equal(samples[0].sources[0], colour(1))
    write_pair(tmp_path / "input" / "Garage2", "garage", ".png", 5)
    with pytest.raises(fusebench.InputError, match="pairs with one name"):
        fusebench.load_dataset("mefb", root=str(tmp_path / "input"))


def test_mefb_subset_with_its_fused_images(shared_data):
    subset = shared_data / "MEFB-subset"
    samples = fusebench.load_dataset("mefb", root=str(subset))
    assert len(samples) == 11 and "Garage" in {s.id for s in samples}
    found = find_results(
        [s.id for s in samples],
        parse_pattern("{root}/output/fused_images/{id}_{method}.*"),
        root=str(subset),
    )
    assert len(found.labels) == 21 and not found.missing and not found.stray
    assert {"DSIFT_EF", "SPD_MEF", "MEF-GAN"} <= set(found.labels)
    by_id = {s.id: s for s in samples}
    fused = fusebench.read_image(found.files["AirBellowsGap"]["DEM"], keep_channels=True)[0]
    assert fused.shape == by_id["AirBellowsGap"].sources[0].shape
