"""Concealed-weapon detection tables of thesis ch. 4.

* Table 4.2 — cluster-number sweep: rows K, columns the mean detection ``accuracy`` and
  ``reliability`` over the samples, with FCM clustering.
* Table 4.3 — clustering schemes (``fcm``, ``kmeans``, ``gmm``) at K = 8 (or the best K of the
  sweep, ``scheme_clusters="best"``: the largest accuracy + reliability, the smaller K on ties).

Scores are :func:`fusebench.applications.cwd.accuracy_reliability` of
:func:`fusebench.applications.cwd.detect_weapon`'s mask against the sample's ground-truth
``meta["target_mask"]`` (the weapon of dataset ``cwd``; masks of user pairs: ``folder`` with
``mask=``), averaged
over the samples with equal weight.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
import pandas as pd

from ..applications.cwd import accuracy_reliability, detect_weapon
from ..color import luminance
from ..errors import InputError, ParameterError

SCORE_COLUMNS = ["accuracy", "reliability"]


def _pairs(samples) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, dict]]:
    pairs = []
    for sample in samples:
        if sample.target_mask is None:
            raise InputError(
                f"cwd_tables: sample {sample.id!r} has no ground-truth target mask "
                "(meta['target_mask'])"
            )
        visible, infrared = sample.sources[0], sample.sources[1]
        pairs.append(
            (
                luminance(np.asarray(visible, float)),
                luminance(np.asarray(infrared, float)),
                np.asarray(sample.target_mask, bool),
                sample.meta,
            )
        )
    if not pairs:
        raise InputError("cwd_tables needs at least one sample")
    return pairs


def _mean_scores(
    pairs, clusters: int, clustering: str, options: dict[str, Any]
) -> tuple[float, float]:
    scores = []
    for visible, infrared, truth, meta in pairs:
        kwargs = dict(options)
        if "weapon" not in kwargs and "weapon" in meta:
            kwargs["weapon"] = meta["weapon"]
        detection = detect_weapon(
            visible, infrared, clusters=int(clusters), clustering=clustering, **kwargs
        )
        scores.append(accuracy_reliability(truth, detection.mask))
    accuracy, reliability = np.mean(np.asarray(scores, dtype=np.float64), axis=0)
    return float(accuracy), float(reliability)


def cwd_tables(
    samples: Iterable,
    *,
    clusters: Sequence[int] = range(2, 9),
    schemes: Sequence[str] = ("fcm", "kmeans", "gmm"),
    scheme_clusters: int | str = 8,
    **options: Any,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Thesis tables 4.2 (cluster-number sweep, FCM) and 4.3 (clustering schemes).

    Parameters
    ----------
    samples : iterable of Sample
        Samples with sources (visible, infrared) and ``meta["target_mask"]`` (e.g. dataset
        ``cwd``). A sample's ``meta["weapon"]`` is used unless ``weapon`` is given.
    clusters : sequence of int
        The K values of the sweep.
    schemes : sequence of str
        Clusterings of table 4.3.
    scheme_clusters : int or "best"
        K of table 4.3: a number, or ``"best"`` for the sweep's best K.
    **options
        Further :func:`~fusebench.applications.cwd.detect_weapon` keywords (``m``,
        ``threshold_membership``, ``pyramid``, ``levels``, ``seed``, ``weapon``).

    Returns
    -------
    sweep, schemes_table : pandas.DataFrame
        ``sweep``: index ``K``, columns ``accuracy``, ``reliability``. ``schemes_table``: index
        ``scheme``, same columns; ``schemes_table.attrs["K"]`` holds the K used.
    """
    for reserved in ("clusters", "clustering"):
        if reserved in options:
            raise ParameterError(f"cwd_tables: {reserved!r} is set by the table, not an option")
    pairs = _pairs(samples)
    ks = [int(k) for k in clusters]
    if not ks or not list(schemes):
        raise InputError("cwd_tables needs at least one K and one clustering scheme")
    sweep = pd.DataFrame(
        [_mean_scores(pairs, k, "fcm", options) for k in ks],
        index=pd.Index(ks, name="K"),
        columns=SCORE_COLUMNS,
    )
    if scheme_clusters == "best":
        total = sweep["accuracy"] + sweep["reliability"]
        k_used = int(total.index[int(np.argmax(total.to_numpy()))])
    elif isinstance(scheme_clusters, (int, np.integer)) and not isinstance(scheme_clusters, bool):
        k_used = int(scheme_clusters)
    else:
        raise ParameterError(
            f"cwd_tables: scheme_clusters must be an integer or 'best', not {scheme_clusters!r}"
        )
    rows = []
    for scheme in schemes:
        if scheme == "fcm" and k_used in sweep.index:
            rows.append(tuple(sweep.loc[k_used, SCORE_COLUMNS]))
        else:
            rows.append(_mean_scores(pairs, k_used, scheme, options))
    table = pd.DataFrame(rows, index=pd.Index(list(schemes), name="scheme"), columns=SCORE_COLUMNS)
    table.attrs["K"] = k_used
    return sweep, table
