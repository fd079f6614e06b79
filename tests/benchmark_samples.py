"""Published VIFB and MEFB values against fusebench's vifb/mefb variants, for the statistics tests.

Both benchmarks stored their numbers with 5 significant digits (VIFB's ``dlmwrite`` files; MEFB's
table was assembled from the same kind of files), so a faithful variant rounds to the published
value exactly.
"""

from __future__ import annotations

from pathlib import Path

from published import MEFB_TABLE_METHODS, mefb_table, vifb_values

from fusebench import read_image, score
from fusebench.metrics.features import FeatureCache

# fused images VIFB scored before they were re-saved in the repository (SOURCES.md)
VIFB_RESAVED_METHODS = {"SwinFusion", "YDTR"}


def printed(value: float) -> float:
    """``value`` as the benchmarks printed it: 5 significant digits."""
    return float(f"{value:.5g}")


def vifb_mismatches(
    shared_data: Path, pairs: tuple[str, ...], metrics: dict[str, str]
) -> tuple[int, list]:
    """(number compared, [(metric, pair, method, ours, published)] differing at 5 digits).

    ``metrics`` maps fusebench names to VIFB's; every method with a fused image is compared
    except the re-saved ones.
    """
    checkout = shared_data / "VIFB-checkout"
    published = {ours: vifb_values(checkout, theirs) for ours, theirs in metrics.items()}
    compared, mismatches = 0, []
    for pair in pairs:
        vi = read_image(checkout / "input" / "VI" / f"{pair}.jpg", keep_channels=True)[0]
        ir = read_image(checkout / "input" / "IR" / f"{pair}.jpg", keep_channels=True)[0]
        features = FeatureCache()
        for path in sorted((checkout / "output" / "fused_images").glob(f"{pair}_*.jpg")):
            method = path.stem[len(pair) + 1 :]
            if method in VIFB_RESAVED_METHODS:
                continue
            fused = read_image(path, keep_channels=True)[0]
            for ours in metrics:
                value = score(
                    ours, fused, sources=[vi, ir], colour="per-channel", features=features
                )
                compared += 1
                if printed(value) != published[ours][pair, method]:
                    mismatches.append((ours, pair, method, value, published[ours][pair, method]))
    return compared, mismatches


def mefb_mismatches(
    shared_data: Path, pairs: dict[str, str], metrics: dict[str, str]
) -> tuple[int, list]:
    """As :func:`vifb_mismatches` for MEFB's table; ``pairs`` maps table names to file stems.

    ``pairs``: e.g. ``{"Door": "input/Door/Door_{}.jpg"}`` with ``{}`` for A or B.
    """
    subset = shared_data / "MEFB-subset"
    _, table = mefb_table(subset)
    compared, mismatches = 0, []
    for pair, pattern in pairs.items():
        a, b = (read_image(subset / pattern.format(side), keep_channels=True)[0] for side in "AB")
        features = FeatureCache()
        for method in MEFB_TABLE_METHODS:
            found = sorted((subset / "output" / "fused_images").glob(f"{pair}_{method}.*"))
            fused = read_image(found[0], keep_channels=True)[0]
            for ours, theirs in metrics.items():
                value = score(ours, fused, sources=[a, b], colour="per-channel", features=features)
                compared += 1
                if printed(value) != table[pair, method, theirs]:
                    mismatches.append((ours, pair, method, value, table[pair, method, theirs]))
    return compared, mismatches
