"""Reproduce MEFB's published Qp (``pblind_prime:mefb``) for every fused image of a checkout.

Run from the project root:

    PYTHONPATH=. python benchmarks/sweep_qp_mefb.py [CHECKOUT] [--record values.tsv]

CHECKOUT holds MEFB's ``input/`` and ``output/fused_images/`` (default: the 11-pair
../shared/data/MEFB-subset; ``git archive 60c32e4 input output`` of the MEFB repository has all
100 pairs). The published table is always read from MEFB-subset. Fused images of another size than
their sources (some of Preschool's and SevenElevenNight's are twice as large) are skipped. Prints
how many values are within 5e-5 relative (the table's 5 significant digits) and within 1e-3, the
median and the largest relative errors, and the worst images. The 100 pairs take hours: with
``--record``, every value is appended to a file as it is computed, and a rerun with the same file
resumes.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

import fusebench
from fusebench.metrics.features import FeatureCache

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from published import MEFB_TABLE_METHODS, mefb_table  # noqa: E402

SUBSET = ROOT.parent / "shared" / "data" / "MEFB-subset"


def find(folder: Path, stem: str) -> Path | None:
    """The file ``stem.*`` of ``folder``, names compared without case (MEFB was written on a
    case-insensitive file system: ``Sky/sKY_a.png`` is its ``Sky_A``)."""
    matches = [path for path in folder.iterdir() if path.stem.lower() == stem.lower()]
    return matches[0] if matches else None


def main(checkout: Path, record: Path | None) -> None:
    read = lambda path: fusebench.read_image(path, keep_channels=True)[0]  # noqa: E731
    pairs, table = mefb_table(SUBSET)
    folders = {path.name.lower(): path for path in (checkout / "input").iterdir()}
    fused_folder = checkout / "output" / "fused_images"
    # the sweep takes hours: each value is appended to the record as it is computed, and a
    # rerun with the same record computes only what it lacks
    done: dict[tuple[str, str], float] = {}
    if record is not None and record.exists():
        for line in record.read_text().splitlines():
            pair, method, value = line.split("\t")
            done[pair, method] = float(value)
    errors, worst, skipped = [], [], []
    for number, pair in enumerate(pairs, 1):
        folder = folders.get(pair.lower())
        if folder is None:
            continue
        print(f"[{number}/{len(pairs)}] {pair}", file=sys.stderr, flush=True)
        sources = None
        cache = FeatureCache()  # one pair's features at a time
        for method in MEFB_TABLE_METHODS:
            path = find(fused_folder, f"{pair}_{method}")
            if path is None or (pair, method, "Qp") not in table:
                continue
            if (pair, method) not in done:
                sources = sources or [read(find(folder, f"{pair}_{side}")) for side in "AB"]
                fused = read(path)
                if fused.shape[:2] != sources[0].shape[:2]:
                    done[pair, method] = float("nan")
                else:
                    done[pair, method] = fusebench.score(
                        "pblind_prime:mefb", fused, sources=sources, features=cache
                    )
                if record is not None:
                    with record.open("a") as file:
                        file.write(f"{pair}\t{method}\t{done[pair, method]!r}\n")
            value = done[pair, method]
            if np.isnan(value):
                skipped.append(f"{pair}_{method}")
                continue
            published = table[pair, method, "Qp"]
            error = abs(value - published) / abs(published)
            errors.append(error)
            worst.append((error, pair, method, published, value))
    errors = np.array(errors)
    print(
        f"Qp: {len(errors)} fused images, {np.sum(errors <= 5e-5)} within 5e-5 relative, "
        f"{np.sum(errors <= 1e-3)} within 1e-3; median {np.median(errors):.1e}, "
        f"largest {errors.max():.1e}"
    )
    print(f"  skipped (not the sources' size): {', '.join(skipped) or 'none'}")
    for error, pair, method, published, value in sorted(worst, reverse=True)[:6]:
        print(f"  {pair} {method}: MEFB {published}, fusebench {value:.6g} ({error:.1e})")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkout", nargs="?", type=Path, default=SUBSET)
    parser.add_argument(
        "--record", type=Path, help="append each value to this file; a rerun resumes from it"
    )
    arguments = parser.parse_args()
    main(arguments.checkout, arguments.record)
