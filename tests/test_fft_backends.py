"""The FFT backends (fusebench.fft): the same results as SciPy's, and how one is chosen."""

import json
import os
import sys

import numpy as np
import pytest
import scipy.fft

import fusebench
from fusebench import cli, fft
from fusebench.bench.provenance import provenance
from fusebench.errors import FuseBenchError, UnknownNameError
from fusebench.metrics.features import FeatureCache
from fusebench.metrics.fmi import fmi_feature
from fusebench.metrics.phase_congruency import LOWPASS_GRIDS, PRESETS, phase_congruency

FAST = ["ducc0", "pyfftw"]
SHAPES = [(37, 50), (48, 64)]  # odd and even sides
TOLERANCE = 1e-12

TINY_SUITE = """
[suite]
name = "tiny"
metrics = ["rmse"]

[[datasets]]
name = "bars"
size = 16

[[algorithms]]
name = "average"
"""


@pytest.fixture(autouse=True)
def automatic_choice(monkeypatch):
    """Every test starts with no backend forced, and leaves none forced."""
    monkeypatch.delenv(fft.BACKEND_VARIABLE, raising=False)


@pytest.fixture(params=FAST)
def fast(request):
    """The name of an installed fast backend (the test is skipped for one not installed)."""
    pytest.importorskip(request.param)
    return request.param


def image_of(shape, seed=0):
    """A smooth image with edges and noise, in 0–255."""
    rows, cols = np.mgrid[: shape[0], : shape[1]]
    noise = np.random.default_rng(seed).normal(0, 4, shape)
    return 100 + 60 * np.sin(rows / 5.0) * np.cos(cols / 7.0) + 50 * (cols > shape[1] / 2) + noise


@pytest.mark.parametrize("shape", SHAPES)
def test_every_transform_agrees_with_scipy(fast, shape):
    rng = np.random.default_rng(1)
    x = rng.standard_normal(shape)
    spectrum = scipy.fft.rfft2(x)
    padded = (shape[0] + 5, shape[1] + 4)
    expected = {
        "rfft2": scipy.fft.rfft2(x),
        "rfft2 padded": scipy.fft.rfft2(x, s=padded),
        "irfft2": scipy.fft.irfft2(spectrum, s=shape),
        "irfft2 in place": scipy.fft.irfft2(spectrum, s=shape),
        "irfft2 padded": scipy.fft.irfft2(spectrum, s=padded),
        "dctn": scipy.fft.dctn(x, norm="ortho"),
    }
    with fft.use_backend(fast):
        found = {
            "rfft2": fft.rfft2(x, workers=2),
            "rfft2 padded": fft.rfft2(x, s=padded),
            "irfft2": fft.irfft2(spectrum, s=shape),
            "irfft2 in place": fft.irfft2(spectrum.copy(), s=shape, overwrite_x=True),
            "irfft2 padded": fft.irfft2(spectrum, s=padded),
            "dctn": fft.dctn(x),
        }
    for name, values in expected.items():
        assert found[name].shape == values.shape, name
        assert np.abs(found[name] - values).max() < TOLERANCE * np.abs(values).max(), name


def test_results_are_new_arrays_and_inputs_are_kept(fast):
    spectrum = scipy.fft.rfft2(np.random.default_rng(2).standard_normal((16, 18)))
    kept = spectrum.copy()
    with fft.use_backend(fast):
        first = fft.irfft2(spectrum, (16, 18))
        first_values = first.copy()
        second = fft.irfft2(spectrum, (16, 18))
    assert np.array_equal(spectrum, kept)  # complex-to-real transforms overwrite unless allowed
    assert not np.shares_memory(first, second)
    assert np.array_equal(first, first_values) and np.array_equal(first, second)


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("preset", sorted(PRESETS))
@pytest.mark.parametrize("lowpass_grid", LOWPASS_GRIDS)
def test_phase_congruency_agrees_with_scipy_on_every_preset(fast, preset, shape, lowpass_grid):
    image = image_of(shape)
    with fft.use_backend("scipy"):
        expected = phase_congruency(image, preset, workers=2, lowpass_grid=lowpass_grid)
    with fft.use_backend(fast):
        found = phase_congruency(image, preset, workers=2, lowpass_grid=lowpass_grid)
    for name in ("pc", "pc_orient", "M", "m"):
        difference = np.abs(getattr(found, name) - getattr(expected, name)).max()
        assert difference < TOLERANCE, name
    # the orientation is an angle, 0 and 180 degrees alike
    turn = np.abs(found.orientation - expected.orientation) % 180
    assert np.minimum(turn, 180 - turn).max() < 1e-9


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize(
    "metric",
    [
        f"{name}{variant}"
        for name in ("qcb", "qcv")
        for variant in ("", ":liu2012", ":vifb", ":mefb")
    ],
)
def test_perceptual_metrics_agree_with_scipy(fast, metric, shape):
    sources = [image_of(shape, 5), image_of(shape, 6)[:, ::-1].copy()]
    sources = [np.clip(source, 0, 255).round() for source in sources]
    fused = (sources[0] + sources[1]) / 2
    values = {}
    for backend in ("scipy", fast):
        with fft.use_backend(backend):
            values[backend] = fusebench.score(
                metric, fused, sources=sources, features=FeatureCache()
            )
    assert values[fast] == pytest.approx(values["scipy"], rel=TOLERANCE, abs=TOLERANCE)


@pytest.mark.parametrize("shape", SHAPES)
def test_fmi_dct_feature_agrees_with_scipy(fast, shape):
    sources = [image_of(shape, 3), image_of(shape, 4)]
    fused = 0.6 * sources[0] + 0.4 * sources[1]
    expected = scipy.fft.dctn(fused, norm="ortho")
    with fft.use_backend("scipy"):
        expected_score = fusebench.score("fmi", fused, sources=sources, feature="dct")
    with fft.use_backend(fast):
        feature = fmi_feature(fused, "dct")
        found_score = fusebench.score("fmi", fused, sources=sources, feature="dct")
    assert np.abs(feature - expected).max() < TOLERANCE * np.abs(expected).max()
    assert found_score == pytest.approx(expected_score, rel=TOLERANCE, abs=TOLERANCE)


def installed(name):
    try:
        __import__(name)
    except ImportError:
        return False
    return True


def test_automatic_choice_is_the_first_installed():
    expected = next(name for name in fft.AUTOMATIC_ORDER if installed(name))
    assert fft.current_backend() == expected


def test_environment_variable_forces_a_backend(monkeypatch, fast):
    monkeypatch.setenv(fft.BACKEND_VARIABLE, "scipy")
    assert fft.current_backend() == "scipy"
    monkeypatch.setenv(fft.BACKEND_VARIABLE, fast.upper())
    assert fft.current_backend() == fast


def test_set_backend_and_use_backend_choose_and_restore(monkeypatch):
    fft.set_backend(" SciPy ")
    assert fft.current_backend() == "scipy"
    # set in the environment, for the worker processes of a run
    assert os.environ[fft.BACKEND_VARIABLE] == "scipy"
    fft.set_backend(None)
    automatic = fft.current_backend()
    monkeypatch.setenv(fft.BACKEND_VARIABLE, "not-a-backend")  # restored, not checked
    with fft.use_backend("scipy"):
        assert fft.current_backend() == "scipy"
    assert os.environ[fft.BACKEND_VARIABLE] == "not-a-backend"
    with fft.use_backend(None):
        assert fft.current_backend() == automatic


def one_line(error):
    message = str(error.value)
    assert "\n" not in message
    return message


def test_an_unknown_backend_is_one_line_with_a_suggestion(monkeypatch):
    with pytest.raises(UnknownNameError) as error:
        fft.set_backend("duc0")
    assert one_line(error) == (
        "unknown FFT backend 'duc0' (FUSEBENCH_FFT): did you mean ducc0? "
        "choose from scipy, ducc0, pyfftw"
    )
    monkeypatch.setenv(fft.BACKEND_VARIABLE, "fftw")
    with pytest.raises(UnknownNameError, match="did you mean pyfftw"):
        phase_congruency(image_of((16, 16)))
    monkeypatch.setenv(fft.BACKEND_VARIABLE, "mkl")
    with pytest.raises(UnknownNameError) as error:
        fft.current_backend()
    assert "did you mean" not in one_line(error)


def test_a_forced_backend_that_is_not_installed_is_one_line(monkeypatch):
    monkeypatch.setitem(sys.modules, "pyfftw", None)  # import pyfftw now fails
    fft._loaded.cache_clear()
    try:
        with pytest.raises(FuseBenchError) as error:
            fft.set_backend("pyfftw")
        assert one_line(error) == (
            "FFT backend pyfftw is not installed: pip install pyFFTW, or unset FUSEBENCH_FFT"
        )
        # the automatic choice passes over it
        assert fft.current_backend() in ("ducc0", "scipy")
    finally:
        fft._loaded.cache_clear()


def test_runs_record_the_backend_and_info_shows_it(capsys, tmp_path, monkeypatch):
    monkeypatch.setenv(fft.BACKEND_VARIABLE, "scipy")
    assert provenance()["fft"] == {"backend": "scipy", "version": scipy.__version__}
    suite = tmp_path / "tiny.toml"
    suite.write_text(TINY_SUITE)
    run_dir = tmp_path / "run"
    assert cli.main(["run", str(suite), "--run-dir", str(run_dir), "-q", "--workers", "1"]) == 0
    capsys.readouterr()
    assert cli.main(["info", str(run_dir)]) == 0
    assert f"  FFT backend: scipy {scipy.__version__}\n" in capsys.readouterr().out
    exported = tmp_path / "runs.json"
    assert cli.main(["export", str(run_dir), "--format", "json", "-o", str(exported)]) == 0
    assert json.loads(exported.read_text())  # the run's scores are there


@pytest.mark.parametrize("backend", ["scipy", "ducc0", "pyfftw"])
def test_results_do_not_depend_on_the_thread_count(backend):
    """ducc0 and FFTW split a transform by thread count, and the last bits follow the split:
    fusebench's transforms (and so phase congruency's maps) are the same on one thread or two."""
    pytest.importorskip(backend)
    image = np.random.default_rng(3).random((96, 130)) * 255
    with fft.use_backend(backend):
        one = fft.rfft2(image, workers=1)
        two = fft.rfft2(image, workers=2)
        np.testing.assert_array_equal(one, two)
        np.testing.assert_array_equal(
            fft.irfft2(one, s=image.shape, workers=1), fft.irfft2(one, s=image.shape, workers=2)
        )
        first = phase_congruency(image, workers=1)
        np.testing.assert_array_equal(first.pc_orient, phase_congruency(image, workers=2).pc_orient)
