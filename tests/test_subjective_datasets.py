"""The subjective-score datasets: ``live`` (release 2 layout) and ``subjective_csv``."""

import re

import numpy as np
import pytest
from scipy.io import savemat

import fusebench
from fusebench.bench import load_suite, run_suite
from fusebench.datasets.subjective import LIVE_TYPES, live, subjective_csv
from fusebench.errors import InputError, ParameterError
from fusebench.images import write_image

SHAPE = (16, 16, 3)
REFERENCES = ("bikes.bmp", "parrots.bmp", "womanhat.bmp")
# scaled down from 227, 233, 174, 174, 174; gblur has two-digit numbers to check numeric order
COUNTS = {"jp2k": 3, "jpeg": 4, "wn": 2, "gblur": 11, "fastfading": 3}
COPIES = {("jp2k", 2), ("gblur", 4), ("gblur", 10), ("fastfading", 1)}  # orgs = 1


def colour(rng):
    return rng.integers(0, 256, SHAPE).astype(float)


def live_entries():
    """(type, number, reference name, orgs, dmos, realigned dmos, std, parameter) in .mat order."""
    entries = []
    for t, kind in enumerate(LIVE_TYPES):
        for number in range(1, COUNTS[kind] + 1):
            copy = (kind, number) in COPIES
            dmos = 0.0 if copy else 10.0 * t + number + 0.25
            entries.append(
                (
                    kind,
                    number,
                    REFERENCES[(number + t) % len(REFERENCES)],
                    float(copy),
                    dmos,
                    dmos + 100.0,
                    1.0 + number / 10,
                    0.5 * number + t,
                )
            )
    return entries


def write_live(root, realigned=True):
    """A scaled-down LIVE release 2 folder; returns {relative path: image written}."""
    rng = np.random.default_rng(3)
    images = {f"refimgs/{name}": colour(rng) for name in REFERENCES}
    entries = live_entries()
    for kind in LIVE_TYPES:
        lines = []
        for entry_kind, number, reference, copy, *_, parameter in entries:
            if entry_kind != kind:
                continue
            image = images[f"refimgs/{reference}"]
            if not copy:
                image = np.clip(image + rng.integers(-40, 41, SHAPE), 0, 255)
            images[f"{kind}/img{number}.bmp"] = image
            lines.append(f"{reference} img{number}.bmp {parameter:g}")
        # real info files are not sorted by image number; one with CRLF and a trailing blank line
        (root / kind).mkdir(parents=True)
        ending = "\r\n" if kind == "jpeg" else "\n"
        (root / kind / "info.txt").write_bytes((ending.join(reversed(lines)) + ending * 2).encode())
    for path, image in images.items():
        write_image(root / path, image)
    row = lambda values: np.array([values], dtype=float)  # noqa: E731 - 1 × N as in the release
    names = np.empty((1, len(entries)), dtype=object)
    names[0, :] = [entry[2] for entry in entries]
    savemat(root / "refnames_all.mat", {"refnames_all": names})
    savemat(
        root / "dmos.mat",
        {"dmos": row([e[4] for e in entries]), "orgs": row([e[3] for e in entries])},
    )
    if realigned:
        savemat(
            root / "dmos_realigned.mat",
            {
                "dmos_new": row([e[5] for e in entries]),
                "orgs": row([e[3] for e in entries]),
                "dmos_std": row([e[6] for e in entries]),
            },
        )
    return images


@pytest.fixture
def live_root(tmp_path):
    root = tmp_path / "databaserelease2"
    return root, write_live(root)


def test_gblur_subset_in_image_order_with_realigned_scores_and_references(live_root):
    root, images = live_root
    samples = fusebench.load_dataset("live", root=str(root), subset="gblur")
    wanted = [e for e in live_entries() if e[0] == "gblur" and not e[3]]
    assert (
        [s.id for s in samples]
        == [f"gblur/img{e[1]}" for e in wanted]
        == [
            "gblur/img1",
            "gblur/img2",
            "gblur/img3",
            "gblur/img5",
            "gblur/img6",
            "gblur/img7",
            "gblur/img8",
            "gblur/img9",
            "gblur/img11",
        ]
    )
    position = {(e[0], e[1]): i for i, e in enumerate(live_entries())}
    for sample, (kind, number, reference, _, _dmos, realigned, std, parameter) in zip(
        samples, wanted
    ):
        assert sample.sources == [] and sample.data_range == 255
        assert list(sample.meta["candidates"]) == ["distorted"]
        np.testing.assert_array_equal(
            sample.meta["candidates"]["distorted"], images[f"gblur/img{number}.bmp"]
        )
        np.testing.assert_array_equal(sample.reference, images[f"refimgs/{reference}"])
        meta = sample.meta
        assert meta["score"] == realigned and meta["score_std"] == pytest.approx(std)
        assert meta["score_file"] == "dmos_realigned.mat"
        assert meta["distortion"] == "gblur" and meta["parameter_name"] == "sigma"
        assert meta["parameter"] == pytest.approx(parameter)
        assert meta["reference_name"] == reference and meta["is_reference"] is False
        assert meta["index"] == position[(kind, number)] + 1
        assert meta["distorted_file"] == str(root / "gblur" / f"img{number}.bmp")
        assert meta["reference_file"] == str(root / "refimgs" / reference)
    # a reference shared by several images is read once
    by_reference = [s.reference for s in samples if s.meta["reference_name"] == "bikes.bmp"]
    assert len(by_reference) > 1 and all(r is by_reference[0] for r in by_reference)


def test_each_subset_is_placed_by_the_counts_of_the_types_before_it(live_root):
    root, images = live_root
    for kind in LIVE_TYPES:
        samples = live(root=str(root), subset=kind, realigned=False)
        wanted = [e for e in live_entries() if e[0] == kind and not e[3]]
        assert [s.id for s in samples] == [f"{kind}/img{e[1]}" for e in wanted]
        assert [s.meta["score"] for s in samples] == [e[4] for e in wanted]
        assert [s.meta["reference_name"] for s in samples] == [e[2] for e in wanted]


def test_original_dmos_without_std(live_root):
    root, _ = live_root
    original = live(root=str(root), subset="jpeg", realigned=False)
    assert [s.meta["score"] for s in original] == [10.0 + n + 0.25 for n in range(1, 5)]
    assert all("score_std" not in s.meta and s.meta["score_file"] == "dmos.mat" for s in original)
    assert original[0].meta["parameter_name"] == "bitrate"
    (root / "dmos_realigned.mat").unlink()  # published separately: dmos.mat is the fallback
    fallback = live(root=str(root), subset="jpeg")
    assert [s.meta["score"] for s in fallback] == [s.meta["score"] for s in original]
    assert fallback[0].meta["score_file"] == "dmos.mat"


def test_all_subsets_with_the_reference_copies_flagged(live_root):
    root, images = live_root
    samples = live(root=str(root), subset="all", include_references=True)
    entries = live_entries()
    assert [s.id for s in samples] == [f"{e[0]}/img{e[1]}" for e in entries]
    copies = [s for s in samples if s.meta["is_reference"]]
    assert {tuple(s.id.split("/img")) for s in copies} == {(k, str(n)) for k, n in COPIES}
    for sample in copies:
        np.testing.assert_array_equal(sample.meta["candidates"]["distorted"], sample.reference)
        assert sample.meta["score"] == 100.0  # realigned DMOS of a copy (0 + 100 in the fixture)
    assert len(live(root=str(root), subset="all")) == len(entries) - len(COPIES)


def test_missing_images_are_reported_together(live_root):
    root, _ = live_root
    (root / "gblur" / "img3.bmp").unlink()
    (root / "gblur" / "img11.bmp").unlink()
    (root / "refimgs" / "parrots.bmp").unlink()  # the reference of gblur img1 and img7
    (root / "jpeg" / "img1.bmp").unlink()  # not in the subset: not looked at
    with pytest.raises(InputError) as caught:
        live(root=str(root), subset="gblur")
    message = str(caught.value)
    assert message.startswith(f"live {root}: 3 problems: ")
    for path in ("gblur/img3.bmp", "gblur/img11.bmp", "refimgs/parrots.bmp"):
        assert f"{root / path}: no such file" in message
    assert "jpeg" not in message


def test_an_unreadable_image_and_a_size_mismatch(live_root):
    root, _ = live_root
    (root / "gblur" / "img1.bmp").write_bytes(b"not a bitmap")
    write_image(root / "gblur" / "img2.bmp", np.zeros((8, 16)))
    with pytest.raises(InputError, match="2 problems") as caught:
        live(root=str(root), subset="gblur")
    message = str(caught.value)
    assert "gblur/img1.bmp: cannot read image" in message
    assert "size mismatch in gblur/img2: gblur/img2.bmp 8×16, refimgs/womanhat.bmp 16×16" in message


def test_structure_problems_are_reported_together(live_root):
    root, _ = live_root
    (root / "refnames_all.mat").unlink()
    (root / "wn" / "info.txt").write_text("bikes.bmp img1.bmp 1\nbikes.bmp img3.bmp 2\nnonsense\n")
    with pytest.raises(InputError) as caught:
        live(root=str(root), subset="gblur")
    message = str(caught.value)
    assert "3 problems" in message
    assert (
        "wn/info.txt line 3: expected '<reference> img<i>.bmp <parameter>', got 'nonsense'"
        in message
    )
    assert "wn/info.txt: lists images up to img3.bmp but not img2.bmp" in message
    assert "refnames_all.mat: no such file" in message


def test_counts_must_agree_with_the_mat_files(live_root):
    root, _ = live_root
    info = root / "fastfading" / "info.txt"
    lines = [line for line in info.read_text().splitlines() if line]
    info.write_text("\n".join(line for line in lines if " img3.bmp " not in line) + "\n")
    with pytest.raises(
        InputError,
        match=re.escape(
            "the info.txt files list 22 images (jp2k 3, jpeg 4, wn 2, gblur 11, fastfading 2) but "
            "dmos_realigned.mat has 23 entries (ordered jp2k, jpeg, wn, gblur, fastfading)"
        ),
    ):
        live(root=str(root), subset="gblur")


def test_the_vectors_must_have_one_length(live_root):
    root, _ = live_root
    savemat(root / "dmos.mat", {"dmos": np.zeros((1, 23)), "orgs": np.zeros((1, 22))})
    with pytest.raises(
        InputError,
        match="the .mat vectors differ in length: dmos.mat dmos 23, "
        "dmos.mat orgs 22, refnames_all.mat refnames_all 23",
    ):
        live(root=str(root), realigned=False)


def test_info_and_refnames_must_name_the_same_reference(live_root):
    root, _ = live_root
    info = root / "gblur" / "info.txt"
    info.write_text(info.read_text().replace("bikes.bmp img3.bmp", "womanhat.bmp img3.bmp"))
    with pytest.raises(
        InputError,
        match=re.escape(
            "gblur/info.txt: img3.bmp is a version of womanhat.bmp but refnames_all entry 12 "
            "names bikes.bmp"
        ),
    ):
        live(root=str(root), subset="gblur")


def test_score_files_with_missing_variables(live_root):
    root, _ = live_root
    savemat(root / "dmos_realigned.mat", {"dmos": np.zeros((1, 23)), "orgs": np.full((1, 23), 2.0)})
    with pytest.raises(InputError) as caught:
        live(root=str(root))
    assert "dmos_realigned.mat: no variable 'dmos_new' (it has dmos, orgs)" in str(caught.value)
    assert "dmos_realigned.mat: orgs should hold only 0 and 1" in str(caught.value)


def test_live_parameters():
    with pytest.raises(ParameterError, match="root is required"):
        fusebench.load_dataset("live")
    with pytest.raises(ParameterError, match="subset='blur' is not one of"):
        fusebench.load_dataset("live", root="/nonexistent", subset="blur")
    with pytest.raises(InputError, match="does not exist"):
        live(root="/nonexistent/live")
    listing = {d["name"]: d for d in fusebench.list_datasets()}
    assert (
        listing["live"]["has_reference"] is True
        and listing["subjective_csv"]["has_reference"] is True
    )


# ---------------------------------------------------------------------------------------------- CSV


def write_csv_set(root, text):
    rng = np.random.default_rng(5)
    images = {
        name: colour(rng)
        for name in ("refs/a.bmp", "refs/b.png", "dist/a1.png", "dist/a2.bmp", "dist/b1.png")
    }
    for path, image in images.items():
        write_image(root / path, image)
    (root / "scores.csv").write_text(text)
    return images


CSV = """distorted, reference ,score,std,distortion,lab
dist/a2.bmp,refs/a.bmp,41.5,3.25,blur,x
dist/a1.png,refs/a.bmp,12,1,"jpeg, strong",y

dist/b1.png,refs/b.png,-3e1,0,noise,
refs/b.png,refs/b.png,0,0,none,z
"""


def test_csv_rows_in_file_order_with_extra_columns(tmp_path):
    images = write_csv_set(tmp_path, CSV)
    samples = fusebench.load_dataset("subjective_csv", root=str(tmp_path))
    assert [s.id for s in samples] == ["dist/a2.bmp", "dist/a1.png", "dist/b1.png", "refs/b.png"]
    assert [s.meta["score"] for s in samples] == [41.5, 12.0, -30.0, 0.0]
    assert [s.meta["score_std"] for s in samples] == [3.25, 1.0, 0.0, 0.0]
    assert [s.meta["distortion"] for s in samples] == ["blur", "jpeg, strong", "noise", "none"]
    assert [s.meta["lab"] for s in samples] == ["x", "y", "", "z"]
    assert [s.meta["line"] for s in samples] == [2, 3, 5, 6]
    assert [s.meta["is_reference"] for s in samples] == [False, False, False, True]
    for sample in samples:
        assert sample.sources == [] and sample.data_range == 255
        np.testing.assert_array_equal(sample.meta["candidates"]["distorted"], images[sample.id])
        np.testing.assert_array_equal(sample.reference, images[sample.meta["reference_name"]])
        assert sample.meta["reference_file"] == str(tmp_path / sample.meta["reference_name"])
        assert sample.meta["distorted_file"] == str(tmp_path / sample.id)
    assert samples[0].reference is samples[1].reference


def test_csv_without_std_in_another_file(tmp_path):
    write_csv_set(tmp_path, "")
    (tmp_path / "lists").mkdir()
    (tmp_path / "lists" / "mos.csv").write_text(
        "score,distorted,reference\n3,dist/a1.png,refs/a.bmp\n"
    )
    samples = subjective_csv(root=str(tmp_path), file="lists/mos.csv")
    assert [s.id for s in samples] == ["dist/a1.png"]
    assert samples[0].meta["score"] == 3.0 and "score_std" not in samples[0].meta


def test_csv_problems_are_reported_together(tmp_path):
    write_csv_set(tmp_path, "")
    (tmp_path / "scores.csv").write_text(
        "distorted,reference,score,std,line\n"
        "dist/a1.png,refs/a.bmp,good,1,a\n"  # non-numeric score
        "dist/a2.bmp,refs/a.bmp,nan,1,b\n"  # NaN score
        "dist/gone.png,refs/a.bmp,1,-2,c\n"  # missing file, negative std
        "dist/b1.png,refs/lost.png,2,1,d\n"  # missing reference
        "dist/a1.png,refs/b.png,3,1,e\n"  # listed twice
        "dist/b1.png,refs/b.png\n"  # too few fields
        ",refs/b.png,4,,f\n"
    )  # no path, no std
    with pytest.raises(InputError) as caught:
        subjective_csv(root=str(tmp_path))
    message = str(caught.value)
    path = tmp_path / "scores.csv"
    expected = [
        "extra column name(s) 'line' are reserved",
        "line 2: score 'good' is not a number",
        "line 3: score is nan (not a finite number)",
        "line 4: std -2 is negative",
        f"{tmp_path / 'dist' / 'gone.png'}: no such file",
        f"{tmp_path / 'refs' / 'lost.png'}: no such file",
        "line 6: dist/a1.png is already listed on line 2",
        "line 7: 2 fields, the header has 5",
        "line 8: no distorted path",
        "line 8: no std",
    ]
    assert message.startswith(f"subjective_csv {path}: {len(expected)} problems: ")
    for fragment in expected:
        assert fragment in message


def test_csv_missing_columns_and_files_at_once(tmp_path):
    write_csv_set(tmp_path, "")
    (tmp_path / "scores.csv").write_text("distorted,ref,mos\ndist/nothing.png,refs/a.bmp,1\n")
    with pytest.raises(InputError) as caught:
        subjective_csv(root=str(tmp_path))
    message = str(caught.value)
    assert "2 problems" in message
    assert "missing column(s) reference, score (the header has 'distorted', 'ref', 'mos'" in message
    assert f"{tmp_path / 'dist' / 'nothing.png'}: no such file" in message


def test_csv_unusable_files(tmp_path):
    with pytest.raises(InputError, match="scores.csv: no such file"):
        subjective_csv(root=str(tmp_path))
    (tmp_path / "scores.csv").write_text("\n\n")
    with pytest.raises(InputError, match="the file is empty"):
        subjective_csv(root=str(tmp_path))
    (tmp_path / "scores.csv").write_text("distorted,reference,score\n")
    with pytest.raises(InputError, match="no data rows after the header"):
        subjective_csv(root=str(tmp_path))
    with pytest.raises(ParameterError, match="root is required"):
        subjective_csv()


def test_a_suite_scores_each_distorted_image_once(tmp_path):
    images = write_csv_set(tmp_path / "data", CSV)
    suite = tmp_path / "suite.toml"
    suite.write_text(
        f'[suite]\nname = "subjective"\nmetrics = ["ssim"]\n\n'
        f'[[datasets]]\nname = "subjective_csv"\nroot = "{tmp_path / "data"}"\n'
    )
    summary = run_suite(load_suite(suite, run_dir=tmp_path / "run"), workers=1, progress=False)
    results = summary.results
    assert summary.ok and len(results) == 4
    assert list(results["sample"]) == ["dist/a2.bmp", "dist/a1.png", "dist/b1.png", "refs/b.png"]
    assert set(results["algorithm"]) == {"distorted"} and set(results["metric"]) == {"ssim"}
    for sample in fusebench.load_dataset("subjective_csv", root=str(tmp_path / "data")):
        value = results.loc[results["sample"] == sample.id, "value"].item()
        assert value == pytest.approx(
            fusebench.score("ssim", images[sample.id], reference=sample.reference)
        )
    assert results.loc[results["sample"] == "refs/b.png", "value"].item() == pytest.approx(1.0)
