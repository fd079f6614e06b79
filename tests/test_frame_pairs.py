"""Reading the frame folders of ``fusebench register``: fusebench.applications.frames."""

import numpy as np
import pytest

from fusebench.applications.frames import read_frame_pairs, warped_names, write_warped_frames
from fusebench.errors import InputError
from fusebench.images import read_image, write_image


def frames(folder, count, size=(6, 5), value=10, dtype_range=255):
    for index in range(count):
        write_image(folder / f"f{index}.png", np.full(size, value + index), dtype_range)


def test_frames_are_paired_by_sorted_name_in_grey(tmp_path):
    frames(tmp_path / "ir", 3)
    write_image(tmp_path / "eo" / "b.png", np.dstack([np.full((6, 5), v) for v in (3, 6, 9)]), 255)
    write_image(tmp_path / "eo" / "a.png", np.full((6, 5), 7), 255)
    write_image(tmp_path / "eo" / "c.png", np.full((6, 5), 8), 255)
    (tmp_path / "eo" / "notes.txt").write_text("not a frame")
    pairs = read_frame_pairs(tmp_path / "ir", tmp_path / "eo")
    assert [p.name for p in pairs.eo_paths] == ["a.png", "b.png", "c.png"]
    assert [float(f[0, 0]) for f in pairs.ir] == [10.0, 11.0, 12.0]
    assert [float(f[0, 0]) for f in pairs.eo] == [7.0, 6.0, 8.0]  # colour: the channel mean
    assert pairs.data_range == 255.0


def test_a_glob_selects_the_frames(tmp_path):
    frames(tmp_path / "ir", 4)
    frames(tmp_path / "eo", 4)
    pairs = read_frame_pairs(
        tmp_path / "ir", tmp_path / "eo", pattern_ir="f[12].png", pattern_eo="f[23].png"
    )
    assert [p.name for p in pairs.ir_paths] == ["f1.png", "f2.png"]
    assert [p.name for p in pairs.eo_paths] == ["f2.png", "f3.png"]


@pytest.mark.parametrize(
    "build, message",
    [
        (lambda root: (frames(root / "ir", 3), frames(root / "eo", 2)), "3 IR frame(s)"),
        (lambda root: (frames(root / "ir", 1), frames(root / "eo", 1)), "at least 2 frame pairs"),
        (
            lambda root: (frames(root / "ir", 2), frames(root / "eo", 2, dtype_range=65535)),
            "differ in data range (255, 65535)",
        ),
        (
            lambda root: (
                frames(root / "ir", 2),
                frames(root / "eo", 1),
                write_image(root / "eo" / "f9.png", np.zeros((4, 4)), 255),
            ),
            "the frames of one folder must share a size",
        ),
        (lambda root: frames(root / "ir", 2), "EO folder"),
    ],
)
def test_inconsistent_folders_are_one_input_error(tmp_path, build, message):
    build(tmp_path)
    with pytest.raises(InputError, match="^[^\n]*$") as error:
        read_frame_pairs(tmp_path / "ir", tmp_path / "eo")
    assert message in str(error.value)


def test_warped_frames_are_written_as_png_with_nan_as_zero(tmp_path):
    eo = [tmp_path / "x.tif", tmp_path / "y.png"]
    names = warped_names(eo)
    assert names == ["x.png", "y.png"]
    with pytest.raises(InputError, match="share a file name stem"):
        warped_names([tmp_path / "x.tif", tmp_path / "x.png"])
    warped = [np.array([[np.nan, 0.5]]), np.array([[1.0, 0.25]])]
    folder = write_warped_frames(tmp_path / "warped", names, warped, 1.0)
    image, data_range = read_image(folder / "x.png")
    assert data_range == 65535.0  # float frames become 16-bit PNGs
    np.testing.assert_array_equal(image, [[0.0, round(0.5 * 65535)]])
