"""Named loaders of the public sets (tno, vifb, mfifb, roadscene, msrs, llvip), dataset_info, and
the suites in suites/."""

import re
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

import fusebench

# registration until fusebench.datasets imports these modules itself
import fusebench.datasets.open_sets  # noqa: F401
import fusebench.datasets.tno  # noqa: F401
from fusebench.bench import load_suite, run_suite
from fusebench.bench.suite import validate_suite
from fusebench.datasets.info import dataset_info
from fusebench.datasets.open_sets import llvip, mfifb, msrs, roadscene, vifb
from fusebench.datasets.tno import tno
from fusebench.errors import InputError, ParameterError
from fusebench.images import read_image, write_image

pytestmark = pytest.mark.slow  # subprocesses, real data or whole runs

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

PROJECT = Path(__file__).resolve().parents[1]
SUITES = sorted((PROJECT / "suites").glob("*.toml"))
SHAPE = (6, 8)
rng = np.random.default_rng(11)


def grey(shape=SHAPE):
    return rng.integers(0, 256, shape).astype(float)


def colour(shape=SHAPE):
    return grey(shape + (3,))


def near_grey(shape=SHAPE):
    """Three channels that differ by a grey level here and there (grey stored as colour)."""
    image = np.repeat(grey(shape)[..., None], 3, axis=2)
    image[0, 0, 2] = 255 - image[0, 0, 2]
    return image


def write_all(root, images):
    for name, image in images.items():
        write_image(root / name, image)
    return images


def problems_of(info):
    """The separate problems of a loader's InputError."""
    return re.split(r" problems?: ", str(info.value), maxsplit=1)[1].split("; ")


# --- tno -----------------------------------------------------------------------------------------


def tno_archive(root):
    """A small archive laid out as every camera system of the real one (see the tno module)."""
    return write_all(
        root,
        {
            "FEL_images/Duine_sequence/visual/7400v.bmp": grey(),
            "FEL_images/Duine_sequence/visual/7401v.bmp": grey(),
            "FEL_images/Duine_sequence/thermal/7400i.bmp": grey(),
            "FEL_images/Duine_sequence/thermal/7401i.bmp": grey(),
            "Athena_images/bunker/IR_bunker_g.bmp": grey(),
            "Athena_images/bunker/bunker_r.bmp": grey(),
            "Athena_images/bunker/VIS_bunker-rg.bmp": colour(),
            "Athena_images/APC_2/view_1/1_fk_ge_03_005.bmp": grey(),
            "Athena_images/APC_2/view_1/2_fk_ge_03_005.bmp": grey(),
            "Athena_images/APC_2/view_1/fk_ge_03_005_rg.bmp": colour(),
            "Athena_images/heather/IR_hei_vis_g.bmp": grey(),
            "Athena_images/heather/VIS_hei_vis_r.bmp": grey(),
            "DHV_images/bench/IR_37rad.bmp": grey(),
            "DHV_images/bench/NIR_37dhvG.BMP": grey(),
            "DHV_images/bench/VIS_37dhvR.BMP": grey(),
            "DHV_images/Fire_sequence/part_1/dhv/DHV2.bmp": colour(),
            "DHV_images/Fire_sequence/part_1/dhv/DHV10.bmp": colour(),
            "DHV_images/Fire_sequence/part_1/thermal/RAD2.bmp": grey(),
            "DHV_images/Fire_sequence/part_1/thermal/RAD10.bmp": grey(),
            "DHV_images/Fire_sequence/part_2/dhv/DHVheli0.bmp": colour(),
            "DHV_images/Fire_sequence/part_2/rad/RADheli0.bmp": grey(),
            "Triclobs_images/Marne_01/Marne_01_Vis.bmp": grey(),
            "Triclobs_images/Marne_01/Marne_01_II.bmp": grey(),
            "Triclobs_images/Marne_01/Marne_01_IR.bmp": grey(),
            "Triclobs_images/Marne_01/Marne_01_REF.bmp": colour(),
            "Triclobs_images/Balls/VIS.bmp": grey(),
            "Triclobs_images/Balls/NIR.bmp": grey(),
            "Triclobs_images/Balls/photo.bmp": colour(),
            "Triclobs_images/Farm/Farm_Vis.bmp": near_grey(),
            "Triclobs_images/Farm/Farm_II.bmp": grey(),
            "Triclobs_images/Farm/Farm_IR.bmp": grey(),
            "Triclobs_images/barbed_wire_2/a_VIS-MarnehNew_24RGB_1110.tif": grey(),
            "Triclobs_images/barbed_wire_2/b_NIR-MarnehNew_24RGB_1110.tif": grey(),
            "Triclobs_images/barbed_wire_2/c_LWIR-MarnehNew_24RGB_1110.tif": grey(),
            "tank/LWIR.tif": near_grey(),
            "tank/Vis.tif": grey(),
        },
    )


@pytest.fixture
def archive(tmp_path):
    images = tno_archive(tmp_path)
    # files the loader must pass over: documents, thumbnails, scripts
    for name in (
        "FEL_images/REFRENCES/ToetIJspeert1997.pdf",
        "Triclobs_images/Balls/Thumbs.db",
        "DHV_images/Fire_sequence/part_2/colfuse.m",
        "README.txt",
    ):
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_bytes(b"not an image")
    return tmp_path, images


def test_tno_every_system(archive):
    root, images = archive
    samples = list(tno(root=str(root)))
    assert [s.id for s in samples] == [
        "Athena/APC_2/view_1",
        "Athena/bunker",
        "Athena/heather",
        "DHV/Fire/part_1/2",
        "DHV/Fire/part_1/10",
        "DHV/Fire/part_2/0",
        "DHV/bench",
        "FEL/Duine/7400",
        "FEL/Duine/7401",
        "Triclobs/Balls",
        "Triclobs/Farm",
        "Triclobs/Marne_01",
        "Triclobs/barbed_wire_2",
        "tank",
    ]
    by_id = {s.id: s for s in samples}

    def files(sample):
        return [str(Path(path).relative_to(root)) for path in sample.meta["source_files"]]

    assert files(by_id["Athena/bunker"]) == [
        "Athena_images/bunker/bunker_r.bmp",
        "Athena_images/bunker/IR_bunker_g.bmp",
    ]
    assert [Path(p).name for p in by_id["Athena/bunker"].meta["other_files"]] == [
        "VIS_bunker-rg.bmp"
    ]
    assert [Path(p).name for p in by_id["Athena/APC_2/view_1"].meta["source_files"]] == [
        "1_fk_ge_03_005.bmp",
        "2_fk_ge_03_005.bmp",
    ]
    assert [Path(p).name for p in by_id["Athena/heather"].meta["source_files"]] == [
        "VIS_hei_vis_r.bmp",
        "IR_hei_vis_g.bmp",
    ]
    assert [Path(p).name for p in by_id["Triclobs/barbed_wire_2"].meta["source_files"]] == [
        "a_VIS-MarnehNew_24RGB_1110.tif",
        "b_NIR-MarnehNew_24RGB_1110.tif",
        "c_LWIR-MarnehNew_24RGB_1110.tif",
    ]
    for sample in samples:
        assert all(source.ndim == 2 and source.shape == SHAPE for source in sample.sources)
        assert sample.reference is None and sample.data_range == 255
    assert by_id["Triclobs/Balls"].source_names == ("visual", "nir")
    assert by_id["Triclobs/Marne_01"].source_names == ("visual", "nir", "thermal")
    assert by_id["FEL/Duine/7400"].source_names == ("visual", "thermal")
    assert by_id["FEL/Duine/7400"].meta | {"source_files": ()} == {
        "system": "FEL",
        "sequence": "Duine",
        "frame": 7400,
        "source_files": (),
        "other_files": (),
    }
    np.testing.assert_array_equal(
        by_id["FEL/Duine/7401"].sources[1], images["FEL_images/Duine_sequence/thermal/7401i.bmp"]
    )

    # DHV false-colour frames: R is the visual band, G the NIR band
    fire = by_id["DHV/Fire/part_1/10"]
    dhv = images["DHV_images/Fire_sequence/part_1/dhv/DHV10.bmp"]
    assert fire.source_names == ("visual", "nir", "thermal")
    assert fire.meta["sequence"] == "Fire/part_1" and fire.meta["frame"] == 10
    np.testing.assert_array_equal(fire.sources[0], dhv[..., 0])
    np.testing.assert_array_equal(fire.sources[1], dhv[..., 1])

    # grey bands stored in colour become their luminance
    farm, tank = by_id["Triclobs/Farm"], by_id["tank"]
    assert farm.meta["grey_from_colour"] == ("visual",) and tank.meta["grey_from_colour"] == (
        "thermal",
    )
    expected = np.round(images["tank/LWIR.tif"] @ [0.299, 0.587, 0.114])
    np.testing.assert_array_equal(tank.sources[1], expected)
    assert [Path(p).name for p in by_id["Triclobs/Marne_01"].meta["other_files"]] == [
        "Marne_01_REF.bmp"
    ]


def test_tno_selection(archive):
    root, _ = archive

    def ids(**params):
        return [s.id for s in tno(root=str(root), **params)]

    assert ids(systems=("fel", "tank")) == ["FEL/Duine/7400", "FEL/Duine/7401", "tank"]
    assert ids(sequences=("Fire",)) == [
        "DHV/Fire/part_1/2",
        "DHV/Fire/part_1/10",
        "DHV/Fire/part_2/0",
    ]
    assert ids(sequences=("FEL/Duine", "Fire/part_2")) == [
        "DHV/Fire/part_2/0",
        "FEL/Duine/7400",
        "FEL/Duine/7401",
    ]
    assert ids(sequences=("APC_2",)) == ["Athena/APC_2/view_1"]
    assert ids(frames=(7401, 10)) == [
        "DHV/Fire/part_1/10",
        "FEL/Duine/7401",
    ]  # stills have no frame
    assert ids(systems=("Triclobs",), exclude=("Triclobs/Farm", "Balls")) == [
        "Triclobs/Marne_01",
        "Triclobs/barbed_wire_2",
    ]
    assert ids(systems=("DHV",), exclude=("DHV/Fire/part_1/2",)) == [
        "DHV/Fire/part_1/10",
        "DHV/Fire/part_2/0",
        "DHV/bench",
    ]

    # bands pick sources in the order given; scenes recorded without one of them are not selected
    triclobs = list(tno(root=str(root), systems=("Triclobs",), bands=("thermal", "visual")))
    assert [s.id for s in triclobs] == [
        "Triclobs/Farm",
        "Triclobs/Marne_01",
        "Triclobs/barbed_wire_2",
    ]
    assert all(s.source_names == ("thermal", "visual") for s in triclobs)
    assert ids(bands=("nir", "visual")) == [
        "DHV/Fire/part_1/2",
        "DHV/Fire/part_1/10",
        "DHV/Fire/part_2/0",
        "DHV/bench",
        "Triclobs/Balls",
        "Triclobs/Farm",
        "Triclobs/Marne_01",
        "Triclobs/barbed_wire_2",
    ]

    # as suite files and the command line give them
    (sample,) = fusebench.load_dataset("tno", root=str(root), systems="FEL", frames="7401")
    assert sample.id == "FEL/Duine/7401"
    with pytest.raises(InputError) as info:
        list(
            tno(
                root=str(root),
                systems=("FEL",),
                sequences=("Dune",),
                frames=(9999,),
                exclude=("x",),
            )
        )
    assert problems_of(info) == [
        "sequences: 'Dune' matches no sequence or scene of FEL",
        "frames: 9999 is in none of the selected sequences",
        "exclude: 'x' matches no sample of the selection",
    ]
    with pytest.raises(InputError, match="no sample matches the selection"):
        list(tno(root=str(root), systems=("Athena",), bands=("nir",)))


@pytest.mark.parametrize(
    "params, message",
    [
        ({}, "root is required"),
        (
            {"root": ".", "systems": ("FEL", "Lynx")},
            "unknown system.*'Lynx'.*valid: Athena, DHV, FEL",
        ),
        ({"root": ".", "bands": ("visual", "uv")}, "bands must be distinct names"),
        ({"root": ".", "bands": ("visual", "visual")}, "bands must be distinct names"),
        ({"root": ".", "frames": ("74x",)}, "frames must be frame numbers"),
    ],
)
def test_tno_bad_parameters(params, message):
    with pytest.raises(ParameterError, match=message):
        list(tno(**params))


def test_tno_folder_problems(tmp_path):
    with pytest.raises(InputError, match="does not exist"):
        list(tno(root=str(tmp_path / "nowhere")))
    with pytest.raises(
        InputError, match="holds none of the camera-system folders.*TNO_Image_Fusion"
    ):
        list(tno(root=str(tmp_path)))
    write_all(tmp_path, {"tank/LWIR.tif": grey(), "tank/Vis.tif": grey()})
    with pytest.raises(InputError, match="1 problem: no folder FEL_images for system FEL$"):
        list(tno(root=str(tmp_path), systems=("FEL", "tank")))


def test_tno_reports_every_problem_at_once(tmp_path):
    write_all(
        tmp_path,
        {
            "FEL_images/Duine_sequence/visual/7400v.bmp": grey(),
            "FEL_images/Duine_sequence/thermal/7400i.bmp": grey(),
            "FEL_images/Duine_sequence/visual/7402v.bmp": grey(),  # no thermal partner
            "FEL_images/Duine_sequence/visual/7403v.bmp": grey(),
            "FEL_images/Duine_sequence/thermal/7403i.bmp": grey(),  # overwritten: corrupt
            "FEL_images/Duine_sequence/visual/7404v.bmp": grey(),
            "FEL_images/Duine_sequence/thermal/7404i.bmp": grey((6, 9)),  # size mismatch
            "FEL_images/Duine_sequence/thermal/scan.bmp": grey(),  # no frame number
            "FEL_images/Tree_sequence/visual/4906v.bmp": grey(),  # no thermal folder at all
            "Athena_images/lake/IR_lake_g.bmp": grey(),
            "Athena_images/lake/IR_lake_copy.bmp": grey(),  # two thermal images
            "Athena_images/lake/VIS_lake_r.bmp": grey(),
            "Triclobs_images/Marne_01/Marne_01_Vis.bmp": grey(),
            "Triclobs_images/Marne_01/Marne_01_II.bmp": grey(),  # thermal image missing
            "Triclobs_images/Odd/VIS.bmp": grey(),
            "Triclobs_images/Odd/NIR.bmp": grey(),
            "Triclobs_images/Odd/LWIR.bmp": grey(),
            "Triclobs_images/Odd/mystery.bmp": grey(),  # names no band
            "DHV_images/Fire_sequence/part_1/dhv/DHV2.bmp": grey(),  # must be false colour
            "DHV_images/Fire_sequence/part_1/thermal/RAD2.bmp": grey(),
        },
    )
    (tmp_path / "FEL_images/Duine_sequence/thermal/7403i.bmp").write_bytes(b"BM truncated")
    with pytest.raises(InputError) as info:
        list(tno(root=str(tmp_path)))
    message = str(info.value)
    assert "\n" not in message and message.startswith(f"tno {tmp_path}: 9 problems: ")
    problems = problems_of(info)
    corrupt = tmp_path / "FEL_images/Duine_sequence/thermal/7403i.bmp"
    assert problems[4].startswith(f"{corrupt}: cannot read image")
    assert problems == [  # by system, scene and frame
        "ambiguous: Athena/lake has Athena_images/lake/IR_lake_copy.bmp, "
        "Athena_images/lake/IR_lake_g.bmp for the thermal band",
        "DHV_images/Fire_sequence/part_1/dhv/DHV2.bmp: a dhv frame must be a false-colour "
        "(visual, NIR, 0) image, found a grey one",
        "FEL_images/Duine_sequence/thermal/scan.bmp: no frame number in the file name",
        "missing partner: FEL/Duine/7402 has FEL_images/Duine_sequence/visual/7402v.bmp "
        "but no thermal frame",
        problems[4],
        "size mismatch in FEL/Duine/7404: FEL_images/Duine_sequence/visual/7404v.bmp 6×8, "
        "FEL_images/Duine_sequence/thermal/7404i.bmp 6×9",
        "FEL/Tree: no thermal frames (no frame folder thermal or rad)",
        "missing partner: Triclobs/Marne_01 has Triclobs_images/Marne_01/Marne_01_Vis.bmp, "
        "Triclobs_images/Marne_01/Marne_01_II.bmp but no thermal image",
        "unrecognised image Triclobs_images/Odd/mystery.bmp: its name gives no band of Triclobs "
        "(visual, nir, thermal)",
    ]
    # only the selection is checked: without the broken scenes, and without the band that is
    # missing, the rest loads
    (sample,) = list(
        tno(
            root=str(tmp_path),
            systems=("Athena", "Triclobs"),
            exclude=("Odd",),
            bands=("visual", "nir"),
        )
    )
    assert sample.id == "Triclobs/Marne_01"


def test_tno_real_fel(shared_data):
    root = shared_data / "TNO"
    samples = list(tno(root=str(root)))
    counts = {
        name: sum(s.meta["sequence"] == name for s in samples)
        for name in ("Duine", "Nato_camp", "Tree")
    }
    assert counts == {"Duine": 23, "Nato_camp": 32, "Tree": 19} and len(samples) == 74
    assert samples[0].id == "FEL/Duine/7400" and samples[-1].id == "FEL/Tree/4918"
    frames = [s.meta["frame"] for s in samples if s.meta["sequence"] == "Duine"]
    assert frames == list(range(7400, 7423))
    thesis = list(tno(root=str(root), sequences=("Duine", "Tree"), frames=(7404, 4906, 4917)))
    assert [s.id for s in thesis] == ["FEL/Duine/7404", "FEL/Tree/4906", "FEL/Tree/4917"]
    for sample in thesis:
        assert sample.source_names == ("visual", "thermal") and sample.data_range == 255
        frame = sample.meta["frame"]
        sequence = root / "FEL_images" / f"{sample.meta['sequence']}_sequence"
        visual, thermal = (
            read_image(sequence / band / f"{frame}{letter}.bmp")[0]
            for band, letter in (("visual", "v"), ("thermal", "i"))
        )
        np.testing.assert_array_equal(sample.sources[0], visual)
        np.testing.assert_array_equal(sample.sources[1], thermal)
        assert sample.sources[0].shape == (270, 360)


def test_tno_problems_in_a_copy_of_the_real_data(shared_data, tmp_path):
    source = shared_data / "TNO" / "FEL_images" / "Duine_sequence"
    copy = tmp_path / "FEL_images" / "Duine_sequence"
    for band, letter in (("visual", "v"), ("thermal", "i")):
        (copy / band).mkdir(parents=True)
        for frame in (7400, 7401, 7402):
            shutil.copy(source / band / f"{frame}{letter}.bmp", copy / band)
    (copy / "thermal" / "7400i.bmp").unlink()  # missing
    (copy / "visual" / "7401v.bmp").write_bytes(b"BM" + bytes(40))  # corrupt
    write_image(copy / "thermal" / "7402i.bmp", grey((270, 361)))  # mismatched
    with pytest.raises(InputError) as info:
        list(tno(root=str(tmp_path)))
    problems = problems_of(info)
    assert len(problems) == 3
    assert problems[0] == (
        "missing partner: FEL/Duine/7400 has "
        "FEL_images/Duine_sequence/visual/7400v.bmp but no thermal frame"
    )
    assert problems[1].startswith(f"{copy / 'visual' / '7401v.bmp'}: ")
    assert problems[2] == (
        "size mismatch in FEL/Duine/7402: FEL_images/Duine_sequence/visual/7402v.bmp "
        "270×360, FEL_images/Duine_sequence/thermal/7402i.bmp 270×361"
    )


# --- vifb, mfifb, roadscene, msrs, llvip ---------------------------------------------------------


def test_vifb_real(shared_data):
    samples = list(vifb(root=str(shared_data / "VIFB")))
    names = sorted(path.stem for path in (shared_data / "VIFB" / "IR").glob("*.jpg"))
    assert [s.id for s in samples] == names and len(samples) == 21
    for sample in samples:
        assert sample.source_names == ("visible", "infrared") and sample.reference is None
        assert sample.sources[0].ndim == 3 and sample.sources[1].ndim == 2
        assert sample.sources[0].shape[:2] == sample.sources[1].shape


def test_mfifb_real(shared_data):
    samples = list(mfifb(root=str(shared_data / "MFIFB")))
    folders = sorted(path.name for path in (shared_data / "MFIFB").iterdir() if path.is_dir())
    # SOURCES.md announces 48 pairs, but lists lytro 20 + mffw 13 + stand 8 + 4 named ones: 45
    assert [s.id for s in samples] == folders and len(samples) == 45
    assert sum(s.id.startswith("lytro_") for s in samples) == 20
    assert all(s.source_names == ("A", "B") for s in samples)
    temple = next(s for s in samples if s.id == "temple")
    assert temple.meta["source_files"][0].endswith("temple/temple_A.bmp")


def test_vifb_fixture_infrared_made_grey_and_problems(tmp_path):
    write_all(tmp_path, {"VI/a.jpg": colour(), "IR/a.jpg": colour()})
    (sample,) = vifb(root=str(tmp_path))
    assert sample.id == "a" and sample.sources[1].ndim == 2
    assert sample.meta["grey_from_colour"] == ("infrared",)
    assert np.array_equal(sample.sources[1], np.round(sample.sources[1]))
    write_all(
        tmp_path,
        {"VI/b.jpg": colour(), "VI/c.jpg": colour((6, 9)), "IR/c.jpg": grey(), "IR/d.jpg": grey()},
    )
    (tmp_path / "VI" / "d.jpg").write_bytes(b"\xff\xd8 not really")
    with pytest.raises(InputError) as info:
        list(vifb(root=str(tmp_path)))
    assert str(info.value).startswith(f"vifb {tmp_path}: 3 problems: ")
    problems = problems_of(info)
    assert problems[0] == "missing partner: b has VI/b.jpg but no match for IR/*.jpg"
    assert problems[1] == "size mismatch in c: VI/c.jpg 6×9, IR/c.jpg 6×8"
    assert problems[2].startswith(f"{tmp_path / 'VI' / 'd.jpg'}: cannot read image")
    with pytest.raises(InputError, match=r"^vifb: root .* does not exist"):
        list(vifb(root=str(tmp_path / "nowhere")))
    with pytest.raises(ParameterError, match="vifb: root is required"):
        list(vifb())


def test_mfifb_fixture(tmp_path):
    images = write_all(
        tmp_path,
        {
            "p1/p1_A.png": colour(),
            "p1/p1_B.bmp": colour(),
            "p2/p2_A.jpg": grey(),
            "p2/p2_B.jpg": grey(),
        },
    )
    samples = list(mfifb(root=str(tmp_path)))
    assert [s.id for s in samples] == ["p1", "p2"]
    np.testing.assert_array_equal(samples[0].sources[1], images["p1/p1_B.bmp"])
    write_all(tmp_path, {"p3/p3_A.png": grey(), "p4/p4_A.png": grey(), "p4/p4_B.png": grey((5, 8))})
    with pytest.raises(InputError) as info:
        list(mfifb(root=str(tmp_path)))
    assert problems_of(info) == [
        "missing partner: p3 has p3/p3_A.png but no match for */*_B.*",
        "size mismatch in p4: p4/p4_A.png 6×8, p4/p4_B.png 5×8",
    ]


def test_roadscene_fixture(tmp_path):
    write_all(
        tmp_path,
        {
            "crop_LR_visible/FLIR_00006.jpg": colour(),
            "cropinfrared/FLIR_00006.jpg": grey(),
            "crop_HR_visible/FLIR_00006.jpg": colour((12, 16)),
            "infrared/FLIR_00006.png": grey((10, 12)),
        },
    )
    (tmp_path / "crop_LR_visible" / "Thumbs.db").write_bytes(b"as the repository ships it")
    (sample,) = roadscene(root=str(tmp_path))
    assert sample.id == "FLIR_00006" and sample.source_names == ("visible", "infrared")
    assert sample.sources[0].shape == SHAPE + (3,) and sample.sources[1].shape == SHAPE


def test_msrs_and_llvip_fixtures(tmp_path):
    write_all(
        tmp_path / "MSRS",
        {
            "test/vi/00004N.png": colour(),
            "test/ir/00004N.png": grey(),
            "train/vi/00001D.png": colour(),
            "train/ir/00001D.png": grey(),
            "test/Segmentation_labels/00004N.png": grey(),
        },
    )
    assert [s.id for s in list(msrs(root=str(tmp_path / "MSRS")))] == ["00004N"]
    (train,) = fusebench.load_dataset("msrs", root=str(tmp_path / "MSRS"), split="train")
    assert train.id == "00001D" and train.source_names == ("visible", "infrared")
    with pytest.raises(ParameterError, match="split='val' is not one of 'test', 'train'"):
        fusebench.load_dataset("msrs", root=str(tmp_path / "MSRS"), split="val")
    write_all(
        tmp_path / "LLVIP",
        {
            "visible/test/190001.jpg": colour(),
            "infrared/test/190001.jpg": colour(),
            "infrared/test/190002.jpg": grey(),
        },
    )
    with pytest.raises(InputError) as info:
        list(llvip(root=str(tmp_path / "LLVIP")))
    assert problems_of(info) == [
        "missing partner: 190002 has infrared/test/190002.jpg but no match for visible/test/*.jpg"
    ]
    (tmp_path / "LLVIP" / "infrared/test/190002.jpg").unlink()
    (sample,) = llvip(root=str(tmp_path / "LLVIP"))
    assert sample.sources[1].ndim == 2 and sample.meta["grey_from_colour"] == ("infrared",)


def test_registered_with_their_parameters():
    info = {d["name"]: d for d in fusebench.list_datasets()}
    assert info["tno"]["params"] == {
        "root": "",
        "systems": (),
        "sequences": (),
        "frames": (),
        "bands": (),
        "exclude": (),
    }
    assert info["tno"]["modalities"] == ("visual", "nir", "thermal")
    for name in ("vifb", "mfifb", "roadscene"):
        assert info[name]["params"] == {"root": ""} and info[name]["has_reference"] is False
    for name in ("msrs", "llvip"):
        assert info[name]["params"] == {"root": "", "split": "test"}
    assert all(
        info[name]["citation"] for name in ("tno", "vifb", "mfifb", "roadscene", "msrs", "llvip")
    )


# --- dataset_info --------------------------------------------------------------------------------


def test_dataset_info_summarises(tmp_path):
    write_all(
        tmp_path,
        {
            "VI/a.jpg": colour(),
            "IR/a.jpg": grey(),
            "VI/b.jpg": colour((4, 8)),
            "IR/b.jpg": grey((4, 8)),
        },
    )
    text = dataset_info("vifb", root=str(tmp_path))
    lines = text.splitlines()
    assert lines[0].startswith("dataset vifb:default: VIFB")
    assert lines[1] == f"parameters: root={tmp_path}"
    assert "samples: 2 (ids a … b)" in lines
    assert "sources: visible, infrared (2)" in lines
    assert any(re.fullmatch(r"  visible: colour 2; values \d+ … \d+", line) for line in lines)
    assert any(re.fullmatch(r"  infrared: grey 2; values \d+ … \d+", line) for line in lines)
    assert "sizes (H × W): 6 × 8 (1); 4 × 8 (1)" in lines
    assert "data range: 255 (2)" in lines
    assert "reference: 0 of 2 samples" in lines
    assert lines[-1] == "problems: none"
    with_reference = dataset_info("bars", size="16")
    assert "reference: 1 of 1 samples; grey 1; values 0 … 255" in with_reference.splitlines()
    candidates = dataset_info("distortions", images="camera", size="64")
    assert "sources: none" in candidates and "candidates: salt_pepper (1); " in candidates


def test_dataset_info_lists_problems(archive):
    root, _ = archive
    (root / "FEL_images/Duine_sequence/visual/7400v.bmp").unlink()
    (root / "tank/Vis.tif").write_bytes(b"II*\x00 broken")
    lines = dataset_info("tno", root=str(root), systems="FEL,tank").splitlines()
    assert lines[1] == f"parameters: root={root}, systems=FEL,tank"
    assert lines[2] == "samples: none loaded, the loader rejected the data"
    assert lines[3] == "problems (2):"
    assert lines[4] == (
        "  - missing partner: FEL/Duine/7400 has "
        "FEL_images/Duine_sequence/thermal/7400i.bmp but no visual frame"
    )
    assert lines[5].startswith(f"  - {root / 'tank' / 'Vis.tif'}: ")  # as the reader words it
    assert dataset_info("tno", root=str(root / "nowhere")).splitlines()[-1] == (
        f"  - tno: root {root / 'nowhere'} does not exist or is not a directory"
    )
    with pytest.raises(ParameterError):
        dataset_info("tno", root=str(root), systems="Lynx")


# --- suites --------------------------------------------------------------------------------------


def needs_shared_data(path: Path) -> bool:
    document = tomllib.loads(path.read_text(encoding="utf-8"))
    return any(
        "shared/data" in str(entry.get("root", "")) for entry in document.get("datasets", [])
    )


@pytest.mark.parametrize("path", SUITES, ids=[path.name for path in SUITES])
def test_every_suite_validates(path, monkeypatch, request):
    if needs_shared_data(path):
        request.getfixturevalue("shared_data")  # skips when ../shared/data is absent
    monkeypatch.chdir(PROJECT)  # suite roots are relative to the project root
    assert validate_suite(path) == []


def test_the_thesis_suites_hold_the_six_methods():
    for name in ("thesis-multifocus", "thesis-night-vision"):
        document = tomllib.loads((PROJECT / "suites" / f"{name}.toml").read_text(encoding="utf-8"))
        assert [(a["name"], a["levels"]) for a in document["algorithms"]] == [
            (method, 4) for method in ("laplacian", "gradient", "rolp", "dwt", "sidwt", "steerable")
        ]
    distortions = tomllib.loads((PROJECT / "suites" / "thesis-distortions.toml").read_text())
    assert "algorithms" not in distortions and distortions["datasets"][0]["name"] == "distortions"


def test_night_vision_suite_runs(shared_data, tmp_path, monkeypatch):
    # 18 tasks (3 frames × 6 methods): 5–15 s with 2 workers
    monkeypatch.chdir(PROJECT)
    suite = load_suite(PROJECT / "suites" / "thesis-night-vision.toml", run_dir=tmp_path / "run")
    summary = run_suite(suite, workers=2, progress=False)
    results = summary.results
    assert summary.ok and (results["status"] == "ok").all()
    assert sorted(results["sample"].unique()) == [
        "FEL/Duine/7404",
        "FEL/Tree/4906",
        "FEL/Tree/4917",
    ]
    assert sorted(results["algorithm"].unique()) == sorted(
        ["laplacian", "gradient", "rolp", "dwt", "sidwt", "steerable"]
    )
    assert results.groupby(["sample", "algorithm"]).ngroups == 18
    assert results["value"].notna().all()
