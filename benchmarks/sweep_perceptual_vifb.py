"""Reproduce VIFB's own Qcb and Qcv values for every fused image it ships (a one-off sweep).

Run from the project root (it needs ../shared/data/VIFB-checkout):

    PYTHONPATH=. python benchmarks/sweep_perceptual_vifb.py [Qcb Qcv]

Prints, per metric, how many of VIFB's values ``qcb:vifb`` / ``qcv:vifb`` (scored with
``colour="per-channel"``) reproduce to VIFB's 5 significant digits, the share within 1e-3
relative, the median relative error, which methods the other values belong to (SwinFusion's and
YDTR's files were re-saved after VIFB scored them) and the worst images.
"""

from __future__ import annotations

import sys
from collections import Counter
from pathlib import Path

import numpy as np

import fusebench
from fusebench.metrics.features import FeatureCache

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from published import vifb_values  # noqa: E402

CHECKOUT = ROOT.parent / "shared" / "data" / "VIFB-checkout"
METRICS = {"Qcb": "qcb:vifb", "Qcv": "qcv:vifb"}


def main(names: list[str]) -> None:
    read = lambda path: fusebench.read_image(path, keep_channels=True)[0]  # noqa: E731
    for vifb_name in names:
        published = vifb_values(CHECKOUT, vifb_name)
        errors, exact, worst, differing = [], 0, [], Counter()
        caches: dict[str, FeatureCache] = {}
        for (pair, method), value in sorted(published.items()):
            fused_path = CHECKOUT / "output" / "fused_images" / f"{pair}_{method}.jpg"
            if not fused_path.exists():
                continue
            cache = caches.setdefault(pair, FeatureCache())
            if len(caches) > 1:  # one pair's cache at a time
                caches = {pair: cache}
            sources = [
                read(CHECKOUT / "input" / "VI" / f"{pair}.jpg"),
                read(CHECKOUT / "input" / "IR" / f"{pair}.jpg"),
            ]
            got = fusebench.score(
                METRICS[vifb_name],
                read(fused_path),
                sources=sources,
                colour="per-channel",
                features=cache,
            )
            error = abs(got - value) / abs(value)
            errors.append(error)
            equal = float(f"{got:.5g}") == value
            exact += equal
            differing[method] += not equal
            worst.append((error, pair, method, value, got))
        errors = np.array(errors)
        print(
            f"{vifb_name}: {len(errors)} images, {exact} equal to 5 significant digits, "
            f"{np.mean(errors <= 1e-3):.1%} within 1e-3 relative, median relative error "
            f"{np.median(errors):.2e}"
        )
        print(
            "  not equal, by method: "
            + ", ".join(f"{method} {count}" for method, count in differing.most_common() if count)
        )
        for error, pair, method, value, got in sorted(worst, reverse=True)[:6]:
            print(f"  {pair} {method}: VIFB {value}, fusebench {got:.6g} ({error:.1e})")


if __name__ == "__main__":
    main(sys.argv[1:] or list(METRICS))
