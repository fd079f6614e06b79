"""Reproduce MEFB's published Qp (``pblind_prime:mefb``) for every fused image of a checkout.

Run from the project root:

    PYTHONPATH=. python benchmarks/sweep_qp_mefb.py [CHECKOUT]

CHECKOUT holds MEFB's ``input/`` and ``output/fused_images/`` (default: the 11-pair
../shared/data/MEFB-subset; ``git archive 60c32e4 input output`` of the MEFB repository has all
100 pairs). The published table is always read from MEFB-subset. Fused images of another size than
their sources (some of Preschool's and SevenElevenNight's are twice as large) are skipped. Prints
how many values are within 5e-5 relative (the table's 5 significant digits) and within 1e-3, the
median and the largest relative errors, and the worst images.
"""

from __future__ import annotations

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


def main(checkout: Path) -> None:
    read = lambda path: fusebench.read_image(path, keep_channels=True)[0]  # noqa: E731
    pairs, table = mefb_table(SUBSET)
    folders = {path.name.lower(): path for path in (checkout / "input").iterdir()}
    fused_folder = checkout / "output" / "fused_images"
    errors, worst, skipped = [], [], []
    for number, pair in enumerate(pairs, 1):
        folder = folders.get(pair.lower())
        if folder is None:
            continue
        print(f"[{number}/{len(pairs)}] {pair}", file=sys.stderr, flush=True)  # hours of work
        sources = [read(find(folder, f"{pair}_{side}")) for side in "AB"]
        cache = FeatureCache()  # one pair's features at a time
        for method in MEFB_TABLE_METHODS:
            path = find(fused_folder, f"{pair}_{method}")
            if path is None or (pair, method, "Qp") not in table:
                continue
            fused = read(path)
            if fused.shape[:2] != sources[0].shape[:2]:
                skipped.append(f"{pair}_{method}")
                continue
            value = fusebench.score("pblind_prime:mefb", fused, sources=sources, features=cache)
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
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else SUBSET)
