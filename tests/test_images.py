"""Image files: round trips at every bit depth, the colour policy, clear errors."""

import numpy as np
import pytest

import fusebench
from fusebench.color import luminance, rgb_to_ycbcr, with_chroma_of, ycbcr_to_rgb
from fusebench.errors import ImageReadError, InputError
from fusebench.images import check_sources, output_image

rng = np.random.default_rng(1)


@pytest.mark.parametrize("suffix", [".png", ".tif", ".bmp"])
@pytest.mark.parametrize("colour", [False, True])
def test_8bit_round_trip_is_exact(tmp_path, suffix, colour):
    shape = (7, 9, 3) if colour else (7, 9)
    image = rng.integers(0, 256, shape).astype(float)
    path = fusebench.write_image(tmp_path / f"a{suffix}", image, 255)
    back, data_range = fusebench.read_image(path)
    assert data_range == 255
    np.testing.assert_array_equal(back, image)


@pytest.mark.parametrize("suffix", [".png", ".tif"])
@pytest.mark.parametrize("colour", [False, True])
def test_16bit_round_trip_is_exact(tmp_path, suffix, colour):
    shape = (5, 6, 3) if colour else (5, 6)
    image = rng.integers(0, 65536, shape).astype(float)
    back, data_range = fusebench.read_image(
        fusebench.write_image(tmp_path / f"a{suffix}", image, 65535)
    )
    assert data_range == 65535
    np.testing.assert_array_equal(back, image)


def test_float_tiff_round_trip(tmp_path):
    image = rng.random((4, 5)).astype(np.float32).astype(float)
    back, data_range = fusebench.read_image(fusebench.write_image(tmp_path / "f.tif", image, 1.0))
    assert data_range == 1.0
    np.testing.assert_array_equal(back, image)


def test_jpeg_reads_as_8bit(tmp_path):
    image = np.full((16, 16), 128.0)
    back, data_range = fusebench.read_image(fusebench.write_image(tmp_path / "a.jpg", image, 255))
    assert data_range == 255 and np.abs(back - 128).max() <= 1


def test_grey_stored_as_rgb_reads_as_grey(tmp_path):
    grey = rng.integers(0, 256, (6, 6)).astype(float)
    back, _ = fusebench.read_image(
        fusebench.write_image(tmp_path / "ir.png", np.dstack([grey] * 3), 255)
    )
    assert back.shape == (6, 6)
    np.testing.assert_array_equal(back, grey)


def test_write_clips_and_rounds(tmp_path):
    back, _ = fusebench.read_image(
        fusebench.write_image(tmp_path / "c.png", np.array([[-3.0, 1.4], [1.6, 300.0]]), 255)
    )
    np.testing.assert_array_equal(back, [[0, 1], [2, 255]])


def test_truncated_file_is_a_read_error(tmp_path):
    path = fusebench.write_image(
        tmp_path / "t.png", rng.integers(0, 256, (64, 64)).astype(float), 255
    )
    path.write_bytes(path.read_bytes()[:100])
    with pytest.raises(ImageReadError, match="t.png"):
        fusebench.read_image(path)


def test_missing_garbage_and_unsupported_files(tmp_path):
    with pytest.raises(ImageReadError, match="no such file"):
        fusebench.read_image(tmp_path / "missing.png")
    (tmp_path / "garbage.bmp").write_bytes(b"not an image at all")
    with pytest.raises(ImageReadError, match="garbage.bmp"):
        fusebench.read_image(tmp_path / "garbage.bmp")
    (tmp_path / "a.gif").write_bytes(b"GIF89a")
    with pytest.raises(ImageReadError, match="unsupported image format"):
        fusebench.read_image(tmp_path / "a.gif")


def test_float_tiff_with_nan_names_the_file(tmp_path):
    import tifffile

    tifffile.imwrite(tmp_path / "nan.tif", np.array([[0.5, np.nan]], dtype=np.float32))
    with pytest.raises(InputError, match="nan.tif.*NaN"):
        fusebench.read_image(tmp_path / "nan.tif")


def test_unsupported_dtype_is_refused(tmp_path):
    import tifffile

    tifffile.imwrite(tmp_path / "i32.tif", np.zeros((3, 3), dtype=np.int32))
    with pytest.raises(ImageReadError, match="unsupported pixel type int32"):
        fusebench.read_image(tmp_path / "i32.tif")
    with pytest.raises(InputError, match="dtype"):
        fusebench.fuse([np.zeros((4, 4), dtype=complex)] * 2, "average")


def test_failed_write_leaves_nothing(tmp_path):
    with pytest.raises(InputError):
        fusebench.write_image(tmp_path / "x.bmp", np.zeros((4, 4)), 65535)
    with pytest.raises(InputError):
        fusebench.write_image(tmp_path / "y.png", np.full((4, 4), np.nan), 255)
    assert list(tmp_path.iterdir()) == []


def test_source_checks():
    with pytest.raises(InputError, match="at least 2"):
        check_sources([])
    with pytest.raises(InputError, match=r"differ in size \(source 1: 4×4, source 2: 4×5\)"):
        check_sources([np.zeros((4, 4)), np.zeros((4, 5))])
    with pytest.raises(InputError, match="source 2: contains 1 NaN/Inf"):
        check_sources([np.zeros((4, 4)), np.array([[np.inf, 0], [0, 0]])])
    with pytest.raises(InputError, match="shape"):
        check_sources([np.zeros((4, 4, 2)), np.zeros((4, 4, 2))])
    # colour and grey of one H × W are compatible
    assert len(check_sources([np.zeros((4, 4, 3)), np.zeros((4, 4))])) == 2


def test_luminance_weights_and_ycbcr_inverse():
    pixel = np.array([[[100.0, 50.0, 200.0]]])
    assert luminance(pixel)[0, 0] == pytest.approx(0.299 * 100 + 0.587 * 50 + 0.114 * 200)
    image = rng.random((5, 5, 3)) * 255
    np.testing.assert_allclose(ycbcr_to_rgb(rgb_to_ycbcr(image)), image, atol=1e-9)
    # grey RGB has zero chroma
    np.testing.assert_allclose(rgb_to_ycbcr(np.full((2, 2, 3), 80.0))[..., 1:], 0, atol=1e-12)


def test_colour_policy_restores_and_averages_chroma():
    colour = rng.random((6, 6, 3)) * 255
    grey = rng.random((6, 6)) * 255
    y = luminance(colour)
    # fusing the colour source's own luminance gives the colour source back
    np.testing.assert_allclose(with_chroma_of(y, [colour, grey]), colour, atol=1e-9)
    other = rng.random((6, 6, 3)) * 255
    chroma = rgb_to_ycbcr(with_chroma_of(y, [colour, other]))[..., 1:]
    expected = (rgb_to_ycbcr(colour)[..., 1:] + rgb_to_ycbcr(other)[..., 1:]) / 2
    np.testing.assert_allclose(chroma, expected, atol=1e-9)


def test_output_image_policy():
    raw = np.array([[-2.0, 10.4], [254.6, 300.0]])
    np.testing.assert_array_equal(output_image(raw, 255), [[0, 10], [255, 255]])
    np.testing.assert_array_equal(output_image(raw, 255, "raw"), raw)
    np.testing.assert_allclose(output_image(np.array([[-0.1, 0.55]]), 1.0), [[0, 0.55]])
    with pytest.raises(InputError):
        output_image(raw, 255, "png")


def _png_header_only(path, width, height):
    """A PNG whose header claims width × height 8-bit grey pixels but whose pixel data is cut."""
    import struct
    import zlib

    def chunk(kind, data):
        return (
            struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
        )

    header = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    path.write_bytes(
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", header)
        + chunk(b"IDAT", b"x\x9c")
        + chunk(b"IEND", b"")
    )
    return path


def test_a_huge_header_is_refused_before_its_pixels_are_decoded(tmp_path):
    path = _png_header_only(tmp_path / "huge.png", 30000, 30000)
    with pytest.raises(
        ImageReadError,
        match=r"30000 x 30000 pixels is more than fusebench reads "
        r"\(100,000,000 pixels; set FUSEBENCH_MAX_PIXELS",
    ):
        fusebench.read_image(path)
    # within the limit the same file gets as far as its (missing) pixels
    small = _png_header_only(tmp_path / "small.png", 300, 300)
    with pytest.raises(ImageReadError, match="cannot read image"):
        fusebench.read_image(small)


@pytest.mark.parametrize("suffix", [".png", ".tif", ".bmp", ".jpg"])
def test_the_pixel_limit_reads_every_format_s_header(tmp_path, monkeypatch, suffix):
    path = fusebench.write_image(tmp_path / f"a{suffix}", np.zeros((10, 12)), 255)
    monkeypatch.setenv("FUSEBENCH_MAX_PIXELS", "120")
    assert fusebench.read_image(path)[0].shape == (10, 12)
    monkeypatch.setenv("FUSEBENCH_MAX_PIXELS", "119")
    with pytest.raises(ImageReadError, match="12 x 10 pixels is more than fusebench reads"):
        fusebench.read_image(path)
    monkeypatch.setenv("FUSEBENCH_MAX_PIXELS", "lots")
    with pytest.raises(ImageReadError, match="FUSEBENCH_MAX_PIXELS must be a positive whole"):
        fusebench.read_image(path)


@pytest.mark.parametrize("planes", [1, 3])
@pytest.mark.parametrize("interlace", [False, True])
def test_plain_8_bit_png_files_read_as_pypng_reads_them(tmp_path, planes, interlace):
    """Such files are decoded by Pillow (faster): the values are pypng's, bit for bit."""
    import png

    from fusebench.images import _pillow_png

    rng = np.random.default_rng(planes)
    pixels = rng.integers(0, 256, (37, 41 * planes)).astype(np.uint8)
    path = tmp_path / "plain.png"
    with open(path, "wb") as handle:
        png.Writer(41, 37, greyscale=planes == 1, interlace=interlace).write(handle, pixels)
    width, height, rows, _ = png.Reader(filename=str(path)).asDirect()
    by_pypng = np.vstack([np.asarray(row, dtype=np.uint8) for row in rows]).reshape(37, 41, planes)
    assert _pillow_png(path) is not None  # the fast path is taken
    image, data_range = fusebench.read_image(path)
    assert data_range == 255 and image.dtype == np.float64
    np.testing.assert_array_equal(image, by_pypng.squeeze(axis=-1) if planes == 1 else by_pypng)


def test_a_png_file_with_a_bad_checksum_is_refused_as_pypng_refuses_it(tmp_path):
    path = fusebench.write_image(tmp_path / "a.png", np.full((8, 8), 7.0), 255)
    data = bytearray(path.read_bytes())
    start = data.index(b"IDAT")
    length = int.from_bytes(data[start - 4 : start], "big")
    data[start + 4 + length] ^= 0xFF  # the pixel chunk's CRC: its data still inflate
    path.write_bytes(bytes(data))
    with pytest.raises(
        ImageReadError, match="cannot read image .ChunkError: Checksum error in IDAT"
    ):
        fusebench.read_image(path)
