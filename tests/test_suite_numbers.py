"""Suites that ``fusebench validate`` used to call valid and ``fusebench run`` then failed on.

Each is rejected by both, by the one rule they share (:meth:`fusebench.registry.Plugin.bind`):
``validate`` lists the problem on its line, ``run`` stops in one line before computing anything.
"""

import pytest

BASE = """\
[suite]
name = "bad"
{settings}

[[datasets]]
name = "bars"
size = 32

[[algorithms]]
name = "average"

[[metrics]]
name = "rmse"

{entry}"""

ALGORITHM = '[[algorithms]]\nname = "{}"\n'
METRIC = '[[metrics]]\nname = "{}"\n'
DATASET = '[[datasets]]\nname = "{}"\nlabel = "extra"\n'

# (settings, entry, what the problem says); {tmp} is a folder that exists
BAD_SUITES = {
    "grid value out of range": (
        "",
        ALGORITHM.format("laplacian") + "levels = [2, -1]\n",
        "levels=-1 is not an integer from 1 to 16",
    ),
    "levels past int-to-str": (
        "",
        ALGORITHM.format("laplacian") + "levels = 20000\n",
        "levels=20000 is not an integer from 1 to 16",
    ),
    "levels that hung": (
        "",
        ALGORITHM.format("dwt") + "levels = 99999999999999999999999\n",
        "levels=99999999999999999999999 is not an integer from 1 to 16",
    ),
    "levels no integer": (
        "",
        ALGORITHM.format("gradient") + "levels = 2.5\n",
        "levels=2.5 is not an integer from 1 to 16",
    ),
    "no histogram bins": (
        "",
        ALGORITHM.format("histeq") + "nbins = 0\n",
        "nbins=0 is not an integer from 2 to 1048576",
    ),
    "no source index": (
        "",
        ALGORITHM.format("select") + "index = -1\n",
        "index=-1 is not an integer from 0 to 255",
    ),
    "fuzzifier of k-means": (
        "",
        ALGORITHM.format("cwd") + "m = 1.0\n",
        "m=1.0 is not a number > 1 and ≤ 100",
    ),
    "zero surround": (
        "",
        ALGORITHM.format("aindane") + "scales = [0, 5]\n",
        "scales=(0, 5): 0 is not a number > 0 and ≤ 1000",
    ),
    "nan threshold": (
        "",
        METRIC.format("pblind_prime") + "threshold = nan\n",
        "threshold=nan is not a number from 0 to 1",
    ),
    "even window": (
        "",
        METRIC.format("fmi") + "window = 4\n",
        "window must be odd, got 4",
    ),
    "ring inside out": (
        "",
        METRIC.format("target_contrast") + "inner = 10\nouter = 5\n",
        "need inner < outer, got inner=10, outer=5",
    ),
    "Shannon's order": (
        "",
        METRIC.format("te") + "q = 1\n",
        "q must differ from 1",
    ),
    "huge timeout": (
        "timeout = 1e300",
        "",
        "[suite] timeout must be a number of seconds > 0 and ≤ 1000000, got 1e+300",
    ),
    "infinite timeout": (
        "timeout = inf",
        "",
        "[suite] timeout must be a number of seconds > 0 and ≤ 1000000, got inf",
    ),
    "tiny bars": (
        "",
        DATASET.format("bars") + "size = 4\n",
        "size=4 is not an integer from 8 to 4096",
    ),
    "negative seed": (
        "",
        DATASET.format("bars") + "seed = -1\n",
        "seed=-1 is not an integer from 0 to 4294967295",
    ),
    "no scenes": (
        "",
        DATASET.format("cwd") + "count = 0\n",
        "count=0 is not an integer from 1 to 1000",
    ),
    "no light": (
        "",
        DATASET.format("irvis") + "low_light = 0\n",
        "low_light=0 is not a number > 0 and ≤ 1",
    ),
    "one frame": (
        "",
        DATASET.format("video") + "frames = 1\n",
        "frames=1 is not an integer from 2 to 1000",
    ),
    "endless blur": (
        "",
        DATASET.format("multifocus") + "sigma = 1e9\n",
        "sigma=1000000000.0 is not a number from 0 to 100",
    ),
    "unknown bundled image": (
        "",
        DATASET.format("distortions") + 'images = ["nope"]\n',
        "unknown bundled image 'nope'",
    ),
    "missing image folder": (
        "",
        DATASET.format("irvis") + 'folder = "{tmp}/missing"\n',
        "missing: no such folder",
    ),
    "unknown distortion type": (
        "",
        DATASET.format("graded_distortions") + 'types = ["nope"]\n',
        "types must be distinct names from",
    ),
    "bad base of a study": (
        "",
        DATASET.format("misregistered") + 'base = {name = "bars", size = 4}\n',
        "dataset bars:default: size=4 is not an integer from 8 to 4096",
    ),
    "one source pattern": (
        "",
        DATASET.format("folder") + 'root = "{tmp}"\nsources = ["*.png"]\n',
        "sources needs two or more glob patterns",
    ),
    "unknown camera system": (
        "",
        DATASET.format("tno") + 'root = "{tmp}"\nsystems = ["nope"]\n',
        "unknown system(s) 'nope'",
    ),
    "missing score file": (
        "",
        DATASET.format("subjective_csv") + 'root = "{tmp}"\nfile = "missing.csv"\n',
        "missing.csv: no such file",
    ),
}


def bad_suite(tmp_path, case):
    settings, entry, message = BAD_SUITES[case]
    path = tmp_path / "bad.toml"
    text = BASE.format(settings=settings, entry=entry)
    path.write_text(text.replace("{tmp}", str(tmp_path)))
    return path, message


def test_the_base_suite_is_valid(cli, tmp_path):
    path = tmp_path / "good.toml"
    path.write_text(BASE.format(settings="", entry=""))
    assert cli("validate", path)[0] == 0


@pytest.mark.parametrize("case", BAD_SUITES)
def test_validate_and_run_reject_the_same_suites(cli, tmp_path, case):
    path, message = bad_suite(tmp_path, case)
    code, out, err = cli("validate", path)
    lines = err.splitlines()
    assert (code, out) == (2, ""), err
    # one line per problem, then the count
    assert len(lines) == 2 and message in lines[0] and lines[1] == f"{path}: 1 problem(s)", err
    assert lines[0].startswith(f"{path}:")
    code, out, err = cli("run", path, "--run-dir", tmp_path / "run", "-j", "1", "-q")
    assert (code, out) == (2, ""), err
    assert err.count("\n") == 1 and message in err and "Traceback" not in err, err
    assert not (tmp_path / "run").exists()  # refused before the run directory was made


def test_at_least_fifteen_different_rejections():
    assert len({message for *_, message in BAD_SUITES.values()}) >= 15
