"""Images with flat windows for the Octave fixture of Piella's ``liu2012`` variant.

tests/data/piella_flat_octave.json holds what Liu's toolbox (``metricPeilla.m`` with
``ssim_index.m``) and MEFB's ``metricsQw.m`` give on exactly these arrays under GNU Octave, and
the round-off Octave's ``filter2`` leaves in flat windows of the levels :data:`LEVELS`; the tests
rebuild the arrays from the recorded kind and seed.

The fixture also holds the values on one channel of MEFB's ICCV_10 (:func:`mef_case`; the bright
source saturates, so many windows are flat or nearly so in both sources).

Run as a script to regenerate the fixture (needs ``octave-cli`` with the image package, bare git
mirrors of zhengliu6699/imageFusionMetrics and xingchenzhang/MEFB, and MEFB-subset)::

    PYTHONPATH=. python tests/piella_flat_cases.py TOOLBOX.git MEFB.git ../shared/data/MEFB-subset

The .m files are exported unchanged into a scratch folder; the images reach Octave as raw
float64, so no value is rounded on the way.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

FIXTURE = Path(__file__).parent / "data" / "piella_flat_octave.json"

# levels of the flat-window round-off table: every 8-bit level and a few others
LEVELS = [float(level) for level in range(256)] + [0.1, 1 / 3, 0.25, 127.5, 254.75, 1000.0, 4095.0]


def _bars() -> tuple[np.ndarray, np.ndarray]:
    """Level 40 with a bar of 200: horizontal in A (rows 56–71, columns 16–111), vertical in B."""
    first = np.full((128, 128), 40.0)
    first[56:72, 16:112] = 200
    second = np.full((128, 128), 40.0)
    second[16:112, 56:72] = 200
    return first, second


def _blocks(rng: np.random.Generator, scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Random 8-bit levels in 16×16 blocks (A) and in 14×14 blocks offset by (3, 5) (B), × scale."""
    first = np.kron(rng.integers(0, 256, (6, 6)), np.ones((16, 16)))[:90, :90]
    second = np.kron(rng.integers(0, 256, (7, 7)), np.ones((14, 14)))[3:93, 5:95]
    return first * scale, second * scale


def _constant(*levels: float, side: int = 16) -> tuple[np.ndarray, ...]:
    return tuple(np.full((side, side), level) for level in levels)


def flat_case(kind: str, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(source A, source B, fused) as float64.

    kind
        ``"bars-max"``, ``"bars-mean"``, ``"bars-first"``: :func:`_bars` fused by max(A, B),
        (A + B + 1) // 2 and A; ``"blocks"``, ``"blocks-max"``: :func:`_blocks`, fused by a
        rounded mean with sparse noise and by the maximum; ``"quarters"``: blocks of levels /4;
        ``"saturated"``: noisy ramps clipped at 0 and 255; ``"constant"``, ``"constant-guard"``,
        ``"constant-wide"``: every window flat (levels 100, 50; 119, 155, where the round-off is
        exactly 0; 120, 77, where λ = 24); ``"quadrants"``: flat halves crossing;
        ``"one-constant"``: A constant, B uniform noise; ``"dots"``: level 200 with sparse ±1
        pixels (tiny non-zero variances); ``"zeros"``: regions of 0 (round-off exactly 0);
        ``"ramps"``: linear ramps, whose Prewitt edge images are flat at non-zero levels
        (``metricsQw.m``).
    """
    rng = np.random.default_rng(seed)
    if kind.startswith("bars-"):
        first, second = _bars()
        fused = {
            "bars-max": np.maximum(first, second),
            "bars-mean": (first + second + 1) // 2,
            "bars-first": first.copy(),
        }[kind]
        return first, second, fused
    if kind in ("blocks", "blocks-max", "quarters"):
        first, second = _blocks(rng, 0.25 if kind == "quarters" else 1.0)
        if kind == "blocks":
            noise = rng.normal(0, 1, first.shape) * (rng.random(first.shape) < 0.02)
            return first, second, np.clip(np.floor((first + second) / 2 + noise + 0.5), 0, 255)
        return first, second, np.maximum(first, second)
    if kind == "saturated":
        y, x = np.mgrid[0:96, 0:96] / 96
        first = 330 * x + 20 * np.sin(9 * y) + rng.normal(0, 3, x.shape) - 30
        second = 300 * (1 - y) + 25 * np.cos(7 * x) + rng.normal(0, 3, x.shape) - 40
        fused = (first + second) / 2 + rng.normal(0, 2, x.shape)
        return tuple(np.clip(np.floor(image + 0.5), 0, 255) for image in (first, second, fused))
    if kind == "constant":
        return _constant(100.0, 50.0, 75.0)
    if kind == "constant-guard":
        return _constant(119.0, 155.0, 75.0)
    if kind == "constant-wide":
        return _constant(120.0, 77.0, 100.0)
    if kind == "quadrants":
        first = np.full((32, 33), 120.0)
        first[:, 16:] = 30
        second = np.full((32, 33), 77.0)
        second[16:] = 200
        return first, second, np.floor((first + second) / 2 + 0.5)
    if kind == "one-constant":
        first = np.full((48, 47), 128.0)
        second = rng.integers(0, 256, first.shape).astype(float)
        return first, second, np.floor((first + second) / 2 + 0.5)
    if kind == "dots":
        first, second, fused = _constant(200.0, 200.0, 200.0, side=80)
        first[rng.random(first.shape) < 0.01] = 201
        second[rng.random(second.shape) < 0.01] = 199
        fused[rng.random(fused.shape) < 0.02] = 202
        return first, second, fused
    if kind == "zeros":
        first = np.zeros((64, 64))
        first[:, 32:] = 90
        second = np.full((64, 64), 17.0)
        second[20:44] = 0
        return first, second, np.maximum(first, second)
    if kind == "ramps":
        y, x = np.mgrid[0:40, 0:44].astype(float)
        first, second = 2 * x + 10, 3 * y + 5
        first[:, 30:] = 70
        return first, second, np.floor((first + second) / 2 + 0.5)
    raise ValueError(kind)


def mef_case(
    subset: Path, pair: str, method: str, channel: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, fused) of MEFB-subset's ``pair`` fused by ``method``: one colour channel of each."""
    import fusebench

    folder = subset / "input" / pair
    paths = [folder / f"{pair}_A.jpg", folder / f"{pair}_B.jpg"]
    paths.append(subset / "output" / "fused_images" / f"{pair}_{method}.jpg")
    images = [fusebench.read_image(path, keep_channels=True)[0] for path in paths]
    return tuple(np.ascontiguousarray(image[..., channel]) for image in images)


MEF_CASES = [("ICCV_10", "DEM", 0), ("ICCV_10", "DEM", 1)]

CASES = [
    ("bars-max", 0),
    ("bars-mean", 0),
    ("bars-first", 0),
    ("blocks", 1),
    ("blocks", 2),
    ("blocks-max", 1),
    ("quarters", 3),
    ("saturated", 4),
    ("constant", 0),
    ("constant-guard", 0),
    ("constant-wide", 0),
    ("quadrants", 0),
    ("one-constant", 5),
    ("dots", 6),
    ("zeros", 0),
    ("ramps", 0),
]


# --- regenerating the fixture --------------------------------------------------------------------

_OCTAVE_SCRIPT = r"""
pkg load image
function x = raw(name, shape)
  fid = fopen(name); x = fread(fid, shape, 'double'); fclose(fid);
end
window = fspecial('gaussian', 11, 1.5); window = window/sum(sum(window));
levels = raw('levels.bin', [1 Inf]);
out = fopen('out.txt', 'w');
for v = levels
  img = v*ones(11);
  mu = filter2(window, img, 'valid');
  fprintf(out, 'level %.17g %.17g\n', v, filter2(window, img.*img, 'valid') - mu*mu);
end
shapes = load('shapes.txt');
for k = 1:rows(shapes)
  A = raw(sprintf('%d_a.bin', k), shapes(k,:));
  B = raw(sprintf('%d_b.bin', k), shapes(k,:));
  F = raw(sprintf('%d_f.bin', k), shapes(k,:));
  fprintf(out, 'case %d %.17g %.17g %.17g\n', k, metricPeilla(A,B,F,1), ...
          metricPeilla(A,B,F,2), metricsQw(A,B,F));
end
fclose(out);
"""


def _export(git_dir: str, path: str, folder: Path) -> str:
    """Write ``path`` of the mirror's HEAD into ``folder``, unchanged; return the commit."""
    text = subprocess.run(
        ["git", f"--git-dir={git_dir}", "show", f"HEAD:{path}"], capture_output=True, check=True
    ).stdout
    (folder / Path(path).name).write_bytes(text)
    return subprocess.run(
        ["git", f"--git-dir={git_dir}", "rev-parse", "--short", "HEAD"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()


def _labelled_cases(subset: Path) -> list[tuple[dict, tuple[np.ndarray, ...]]]:
    synthetic = [({"kind": kind, "seed": seed}, flat_case(kind, seed)) for kind, seed in CASES]
    real = [
        (
            {"pair": pair, "method": method, "channel": channel},
            mef_case(subset, pair, method, channel),
        )
        for pair, method, channel in MEF_CASES
    ]
    return synthetic + real


def _run_octave(toolbox: str, mefb: str, subset: Path) -> tuple[dict, list[str]]:
    labelled = _labelled_cases(subset)
    with tempfile.TemporaryDirectory() as scratch:
        folder = Path(scratch)
        commits = [
            _export(toolbox, "metricPeilla.m", folder),
            _export(toolbox, "ssim_index.m", folder),
            _export(mefb, "metrics/metricsQw.m", folder),
        ]
        np.array(LEVELS).tofile(folder / "levels.bin")
        for number, (_, images) in enumerate(labelled, start=1):
            for name, image in zip("abf", images):
                image.T.tofile(folder / f"{number}_{name}.bin")  # column-major for fread
        shapes = [images[0].shape for _, images in labelled]
        np.savetxt(folder / "shapes.txt", shapes, fmt="%d")
        (folder / "run.m").write_text(_OCTAVE_SCRIPT)
        subprocess.run(["octave-cli", "run.m"], cwd=folder, check=True, capture_output=True)
        lines = (folder / "out.txt").read_text().split("\n")
    result: dict = {"levels": [], "cases": []}
    for line in filter(None, lines):
        tag, *fields = line.split()
        if tag == "level":
            result["levels"].append([float(fields[0]), float(fields[1])])
        else:
            label = labelled[int(fields[0]) - 1][0]
            q, qw, mefb_qw = map(float, fields[1:])
            values = {"metricPeilla_1": q, "metricPeilla_2": qw, "metricsQw": mefb_qw}
            result["cases"].append({**label, **values})
    return result, commits


def main(toolbox: str, mefb: str, subset: str) -> None:
    result, (peilla, _, qw) = _run_octave(toolbox, mefb, Path(subset))
    comment = (
        f"Liu's imageFusionMetrics (commit {peilla}) metricPeilla.m and ssim_index.m and MEFB's "
        f"(commit {qw}) metrics/metricsQw.m run unchanged in GNU Octave 7.3 (image package "
        "2.14, reference BLAS) on tests/piella_flat_cases.py:flat_case(kind, seed) and "
        "mef_case(MEFB-subset, pair, method, channel) (A, B, F) as float64: metricPeilla(A, B, "
        "F, 1), metricPeilla(A, B, F, 2), metricsQw(A, B, F). "
        "'levels': [v, filter2(w, (v·ones(11)).^2, 'valid') − filter2(w, v·ones(11), 'valid')^2] "
        "with ssim_index.m's window w, the round-off of a flat window at level v. Regenerate: "
        "python tests/piella_flat_cases.py TOOLBOX.git MEFB.git MEFB-subset."
    )
    text = json.dumps({"comment": comment, "levels": "LEVELS", "cases": result["cases"]}, indent=1)
    rows = ",\n".join(f"  {json.dumps(pair)}" for pair in result["levels"])
    FIXTURE.write_text(text.replace('"LEVELS"', f"[\n{rows}\n ]") + "\n")  # a level per line


if __name__ == "__main__":
    main(*sys.argv[1:4])
