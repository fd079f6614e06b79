"""The public functions: fuse, score, score_many, and the registry listings."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from functools import partial
from typing import TYPE_CHECKING, Any

import numpy as np

from .color import (
    check_colour_mode,
    grey_luminance,
    is_colour,
    luminance,
    matlab_grey,
    with_chroma_of,
)
from .datasets.sample import collect_samples
from .errors import FuseBenchError, InputError, ParameterError, PluginError, RegistrationError
from .images import (
    check_data_range,
    check_image,
    check_output_mode,
    check_sources,
    output_image,
    read_only,
)
from .metrics.features import FeatureCache
from .registry import ALGORITHMS, DATASETS, METRICS, MetricInfo, Plugin

if TYPE_CHECKING:  # importing fusebench.datasets loads every built-in dataset: not here
    from .datasets.sample import Sample


def fuse(
    sources: Sequence[np.ndarray],
    algorithm: str,
    *,
    variant: str | None = None,
    output: str = "raw",
    data_range: float = 255,
    **params: Any,
) -> np.ndarray:
    """Fuse registered source images with a fusion algorithm.

    Parameters
    ----------
    sources : sequence of ndarray
        Two or more images of one H × W, grey (H, W) or RGB (H, W, 3), in their native scale.
    algorithm : str
        Registered name, optionally ``"name:variant"`` (see :func:`list_algorithms`).
    variant : str, optional
        Variant, instead of the ``name:variant`` form.
    output : {"raw", "image"}
        What to return (docs/conventions.md, "Fused output"):

        ``"raw"`` (default)
            The algorithm's float64 array as computed: it may leave ``[0, data_range]`` and hold
            fractions.
        ``"image"``
            What a suite's metrics see with its default ``output = "image"``, and what
            ``fusebench fuse`` writes: clipped to ``[0, data_range]`` and, for integer ranges,
            rounded (:func:`fusebench.images.output_image`). Score this to get a suite's numbers.

        The default stays ``"raw"``: code written before the option gets the numbers it always
        got, and "image" needs the sources' ``data_range``, which a default could only guess (255
        would ruin 16-bit and [0, 1] float images).
    data_range : float
        The sources' range (255, 65535 or 1.0; a sample's ``data_range``), for
        ``output="image"``; ignored for ``"raw"``.
    **params
        Algorithm parameters (e.g. ``levels=4``, ``rule="max-abs"``).

    Returns
    -------
    ndarray of float64
        The fused image: (H, W), or (H, W, 3) when a source is colour — the luminance of all
        sources is fused and the colour sources' chrominance restored (averaged if several).

    Raises
    ------
    InputError
        Invalid sources, ``output`` not "raw" or "image", or a ``data_range`` that is not positive.
    FuseBenchError
        The algorithm returned the wrong shape or NaN/Inf values.
    PluginError
        The algorithm wrote into its sources (they are handed to it read-only) or returned
        complex values.

    Examples
    --------
    >>> import fusebench
    >>> pair = fusebench.load_dataset("bars", size=32)[0]
    >>> raw = fusebench.fuse(pair.sources, "laplacian", levels=3)
    >>> image = fusebench.fuse(
    ...     pair.sources, "laplacian", levels=3, output="image", data_range=pair.data_range
    ... )
    >>> bool(raw.min() < 0), float(image.min()), bool((image == image.round()).all())
    (True, 0.0, True)
    """
    plugin = ALGORITHMS.get(algorithm, variant)
    kwargs = plugin.bind(params)
    check_output_mode(output)
    if output == "image":
        check_data_range(data_range)
    checked = check_sources(sources)
    given = [read_only(luminance(s)) for s in checked]
    fused_y = real_array(plugin, call_plugin(plugin, given, **kwargs))
    expected = checked[0].shape[:2]
    if fused_y.shape != expected:
        raise FuseBenchError(
            f"algorithm {plugin.key} returned shape {fused_y.shape}, expected {expected}"
        )
    if not np.all(np.isfinite(fused_y)):
        raise FuseBenchError(f"algorithm {plugin.key} produced NaN/Inf values")
    if not fused_y.flags.writeable:  # a source handed back: the caller gets an array of its own
        fused_y = fused_y.copy()
    return output_image(with_chroma_of(fused_y, checked), data_range, output)


def call_plugin(plugin: Plugin, *args: Any, **kwargs: Any) -> Any:
    """``plugin.func(*args, **kwargs)``, with a plugin's breach of its contract as one error.

    Raises
    ------
    PluginError
        It wrote into one of its read-only input arrays (or cached features), or called
        ``sys.exit``.
    """
    try:
        return plugin.func(*args, **kwargs)
    except ValueError as exc:
        # numpy's words for a write into a read-only array: "assignment destination is
        # read-only", "output array is read-only", "buffer source array is read-only" …
        if "read-only" not in str(exc):
            raise
        raise PluginError(
            f"{plugin.kind} {plugin.key} must not modify its inputs, which are read-only "
            f"(copy an array before changing it): {type(exc).__name__}: {exc}"
        ) from None
    except SystemExit as exc:
        raise PluginError(f"{plugin.kind} {plugin.key} called sys.exit({exc.code!r})") from None


def real_array(plugin: Plugin, result: Any) -> np.ndarray:
    """An algorithm's result as float64; complex values are an error, not a dropped imaginary part.

    Raises
    ------
    PluginError
        The result is complex (even with zero imaginary parts).
    """
    array = np.asarray(result)
    if array.dtype.kind == "c":
        raise PluginError(f"{plugin.kind} {plugin.key} returned complex values")
    return array.astype(np.float64, copy=False)


def real_value(plugin: Plugin, result: Any) -> float:
    """A metric's result as a float; a complex one is an error, not a dropped imaginary part.

    Raises
    ------
    PluginError
        The result is complex (even with a zero imaginary part).
    """
    # float() would drop the imaginary part of a numpy complex, with a ComplexWarning
    if isinstance(result, (complex, np.complexfloating)) or (
        isinstance(result, np.ndarray) and result.dtype.kind == "c"
    ):
        raise PluginError(f"{plugin.kind} {plugin.key} returned complex values")
    return float(result)


def score(
    metric: str,
    fused: np.ndarray,
    *,
    sources: Sequence[np.ndarray] | None = None,
    reference: np.ndarray | None = None,
    target_mask: np.ndarray | None = None,
    data_range: float = 255,
    variant: str | None = None,
    features: FeatureCache | None = None,
    colour: str = "luminance",
    **params: Any,
) -> float:
    """Score a fused image with a registered metric.

    Parameters
    ----------
    metric : str
        Registered name, optionally ``"name:variant"`` (see :func:`list_metrics`).
    fused : ndarray
        The fused image, (H, W) or (H, W, 3), scored as given: pass ``fuse(..., output="image",
        data_range=...)`` for the numbers a suite gives with its default ``output = "image"``.
    sources : sequence of ndarray, optional
        The source images; required by blind metrics.
    reference : ndarray, optional
        The ground truth; required by reference metrics.
    target_mask : ndarray of bool, optional
        The ground-truth target region (H, W); required by target metrics (``kind="target"``).
    data_range : float
        255, 65535, or 1.0 for normalised float data; sets PSNR's peak, SSIM's constants and
        the histogram bins.
    variant : str, optional
        Variant, instead of the ``name:variant`` form.
    features : FeatureCache, optional
        Cache of per-image features (phase congruency, gradients) shared between calls; pass one
        to score several metrics or fused images of one sample without recomputing the sources'
        features (or validating the sources again). Default: a fresh cache for this call.
    colour : {"luminance", "per-channel"}
        How colour (H, W, 3) images reach a metric that does not declare colour support
        (``info.colour``; such metrics always get the images unchanged):

        ``"luminance"`` (default)
            Every colour image is reduced to its BT.601 luminance; one whose three channels are
            exactly equal is taken as its first channel, so it scores exactly as its grey version.
        ``"per-channel"``
            As the MATLAB code of the VIFB and MEFB benchmarks: a colour fused image is scored
            channel by channel — channel k against channel k of each colour source and reference
            and against grey ones as they are — and the mean of the three scores returned. A grey
            fused image is scored once, against colour sources and reference reduced with MATLAB's
            ``rgb2gray`` weights (unrounded). A grey-looking colour fused image is not collapsed
            (read files with ``read_image(path, keep_channels=True)`` to keep what MATLAB sees).

        The views (channels, grey reductions) are taken through ``features``, so each is derived
        and hashed once per cache.
    **params
        Metric parameters.

    Returns
    -------
    float
        The metric's value (for ``colour="per-channel"`` and a colour fused image, the mean of the
        three channel scores).

    Raises
    ------
    ParameterError
        ``colour`` is not one of :data:`fusebench.color.COLOUR_MODES`.
    InputError
        A required image is missing or the images' sizes differ.
    PluginError
        The metric wrote into an image or a cached feature (they are handed to it read-only) or
        returned a complex value.
    """
    plugin = METRICS.get(metric, variant)
    kwargs = plugin.bind(params)
    check_colour_mode(colour)
    check_data_range(data_range)
    features = features if features is not None else FeatureCache()
    # every image reaches the metric read-only: it cannot change the caller's arrays, the sample
    # the next metric scores, or the features cached for them
    fused = features.read_only(check_image(fused, "fused image"))
    info = _metric_info(plugin)
    kind = info.kind
    if kind == "reference":
        if reference is None:
            raise InputError(f"metric {plugin.key} needs a reference image")
        reference = features.checked_image(reference, "reference image")
        compared = slice(None) if info.colour else slice(0, 2)
        if reference.shape[compared] != fused.shape[compared]:
            raise InputError(
                f"reference {reference.shape} and fused image {fused.shape} differ in shape"
            )
    else:
        reference = None
    checked = None
    if needs_sources(plugin):
        if sources is None:
            raise InputError(f"metric {plugin.key} needs the source images")
        checked = check_sources(sources, check=features.checked_image)
        if checked[0].shape[:2] != fused.shape[:2]:
            raise InputError(
                f"sources {checked[0].shape[:2]} and fused image {fused.shape[:2]} differ in size"
            )
    if kind == "target":
        if target_mask is None:
            raise InputError(f"metric {plugin.key} needs a target mask")
        target_mask = np.asarray(target_mask)
        if target_mask.shape != fused.shape[:2]:
            raise InputError(
                f"target mask {target_mask.shape} and fused image {fused.shape[:2]} differ in size"
            )
        target_mask = features.read_only(target_mask.astype(bool, copy=False))

    views: list[Callable[[np.ndarray], np.ndarray]]
    if info.colour:
        views = [lambda image: image]
    elif colour == "per-channel" and is_colour(fused):
        views = [partial(_channel_view, features, index=k) for k in range(3)]
    else:
        reduce = grey_luminance if colour == "luminance" else matlab_grey
        views = [partial(_grey_view, features, reduce)]
    accepted = info.inputs
    values = []
    for view in views:
        supplied: dict[str, Any] = {
            "fused": view(fused),
            "data_range": float(data_range),
            "features": features,
        }
        if reference is not None:
            supplied["reference"] = view(reference)
        if checked is not None:
            supplied["sources"] = [view(s) for s in checked]
        if kind == "target":
            supplied["target_mask"] = target_mask
        given = {k: v for k, v in supplied.items() if k in accepted}
        values.append(real_value(plugin, call_plugin(plugin, **given, **kwargs)))
    # MATLAB's mean(g) of the channel scores: summed in order, divided by their count
    return values[0] if len(values) == 1 else sum(values) / len(values)


def score_many(
    metrics: Sequence[str],
    fused: np.ndarray,
    *,
    sources: Sequence[np.ndarray] | None = None,
    reference: np.ndarray | None = None,
    target_mask: np.ndarray | None = None,
    data_range: float = 255,
    features: FeatureCache | None = None,
    colour: str = "luminance",
    params: Mapping[str, Mapping[str, Any]] | None = None,
) -> dict[str, float]:
    """Score one fused image with several metrics, sharing one feature cache between them.

    Each value equals :func:`score` of that metric alone; the sources' and the fused image's
    features (gradients, phase congruency, colour views) are computed once for all of them.

    Parameters
    ----------
    metrics : sequence of str
        Registered names, ``"name"`` or ``"name:variant"``, each listed once.
    fused, sources, reference, target_mask, data_range, colour
        As for :func:`score`.
    features : FeatureCache, optional
        The cache to share (and keep for further calls, e.g. other fused images of the same
        sources). Default: a fresh one for this call.
    params : mapping, optional
        Parameters per metric, keyed as the metric is written in ``metrics``
        (``{"te": {"q": 1.5}}``).

    Returns
    -------
    dict of str to float
        Metric, as written in ``metrics`` → value, in the order of ``metrics``.

    Raises
    ------
    ParameterError
        ``metrics`` is a single string, lists a metric twice, or ``params`` names a metric it
        does not list.
    UnknownNameError, InputError
        As :func:`score` raises them; every name and parameter is checked before any metric runs.

    Examples
    --------
    >>> import fusebench
    >>> pair = fusebench.load_dataset("bars", size=32)[0]
    >>> fused = fusebench.fuse(
    ...     pair.sources, "laplacian", levels=3, output="image", data_range=pair.data_range
    ... )
    >>> scores = fusebench.score_many(
    ...     ["rmse", "ssim", "qabf", "te"],
    ...     fused,
    ...     sources=pair.sources,
    ...     reference=pair.reference,
    ...     data_range=pair.data_range,
    ...     params={"te": {"q": 1.5}},
    ... )
    >>> {label: round(value, 4) for label, value in scores.items()}
    {'rmse': 16.3502, 'ssim': 0.9709, 'qabf': 0.7639, 'te': 0.6207}
    >>> scores["rmse"] == fusebench.score("rmse", fused, reference=pair.reference)
    True
    """
    if isinstance(metrics, str):
        raise ParameterError(f"metrics must be a list of metric names, not the string {metrics!r}")
    labels = list(metrics)
    repeated = sorted({label for label in labels if labels.count(label) > 1})
    if repeated:
        raise ParameterError(f"metrics lists {', '.join(map(repr, repeated))} more than once")
    given = dict(params or {})
    stray = [label for label in given if label not in labels]
    if stray:
        raise ParameterError(
            f"params names {', '.join(map(repr, stray))}, which metrics does not list"
        )
    for label in labels:  # a typo fails before anything is computed
        METRICS.get(label).bind(dict(given.get(label, {})))
    features = features if features is not None else FeatureCache()
    return {
        label: score(
            label,
            fused,
            sources=sources,
            reference=reference,
            target_mask=target_mask,
            data_range=data_range,
            features=features,
            colour=colour,
            **given.get(label, {}),
        )
        for label in labels
    }


def _channel_view(features: FeatureCache, image: np.ndarray, index: int) -> np.ndarray:
    """Channel ``index`` of a colour image (a grey one as it is), one cached array per content."""
    if not is_colour(image):
        return image
    return features.view("channel", _take_channel, image, index=index)


def _take_channel(image: np.ndarray, index: int) -> np.ndarray:
    return image[..., index]


def _grey_view(
    features: FeatureCache, reduce: Callable[[np.ndarray], np.ndarray], image: np.ndarray
) -> np.ndarray:
    """``reduce(image)`` of a colour image (a grey one as it is), one cached array per content."""
    if not is_colour(image):
        return image
    # the reduction's name is part of the key: luminance and MATLAB grey of one image differ
    return features.view("grey", lambda array, method: reduce(array), image, method=reduce.__name__)


def _describe(plugin: Plugin) -> dict[str, Any]:
    return {
        "name": plugin.name,
        "variant": plugin.variant,
        "description": plugin.description,
        "params": plugin.params,
        **plugin.meta,
    }  # a metric's meta mirrors its MetricInfo


def list_algorithms() -> list[dict[str, Any]]:
    """Every registered algorithm variant with its parameters and metadata."""
    return [_describe(p) for p in ALGORITHMS]


def list_metrics() -> list[dict[str, Any]]:
    """Every registered metric variant with its metadata.

    The metadata are those of :class:`~fusebench.registry.MetricInfo`: direction, kind, inputs,
    range, citation, colour, summary.
    """
    return [_describe(p) for p in METRICS]


def list_datasets() -> list[dict[str, Any]]:
    """Every registered dataset with its parameters and metadata."""
    return [_describe(p) for p in DATASETS]


def load_dataset(name: str, **params: Any) -> list[Sample]:
    """Samples of a registered dataset (see :class:`fusebench.datasets.Sample`).

    Parameters
    ----------
    name : str
        Registered dataset name (see :func:`list_datasets`).
    **params
        Dataset parameters (e.g. ``seed``, ``size``).

    Returns
    -------
    list of Sample

    Raises
    ------
    PluginError
        The plugin raised an error other than a :class:`FuseBenchError`, yielded something
        other than a Sample, or two samples with one id.
    """
    plugin = DATASETS.get(name)
    kwargs = plugin.bind(params)
    return collect_samples(plugin.key, partial(plugin.func, **kwargs))


def is_applicable(metric: Plugin, sample: Sample) -> bool:
    """Whether a metric can score a :class:`~fusebench.datasets.sample.Sample`.

    Reference metrics need a ground truth, blind ones sources, target ones a target mask (and the
    sources too when the function takes them); metrics of the fused image alone apply everywhere.
    """
    kind = _metric_info(metric).kind
    if kind == "reference":
        return sample.reference is not None
    if kind == "target" and sample.target_mask is None:
        return False
    return bool(sample.sources) or not needs_sources(metric)


def needs_sources(metric: Plugin) -> bool:
    """Whether the metric's function takes the sources (blind metrics, some target ones)."""
    return _metric_info(metric).takes_sources


def _metric_info(metric: Plugin) -> MetricInfo:
    """The metric's :class:`~fusebench.registry.MetricInfo` (every metric registered has one)."""
    if metric.info is None:
        raise RegistrationError(
            f"{metric.kind} {metric.key} has no metric information (not registered by "
            f"register_metric)"
        )
    return metric.info


def colour_note(sources: Sequence[np.ndarray]) -> str:
    """A sentence for reports on how colour was handled, or '' for grey sources."""
    count = sum(is_colour(s) for s in sources)
    if count == 0:
        return ""
    if count == 1:
        return "luminance (BT.601 Y) fused; chrominance of the colour source restored"
    return "luminance (BT.601 Y) fused; chrominance averaged over the colour sources"


def scoring_note(colour: str) -> str:
    """A sentence for reports on how colour images were scored in a ``colour`` mode."""
    if colour == "per-channel":
        return (
            "colour images scored per RGB channel (against the same channel of colour sources, "
            "grey sources as they are) and the channel scores averaged"
        )
    return "colour images scored on their luminance (BT.601 Y)"
