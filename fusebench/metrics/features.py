"""The feature cache: expensive per-image intermediates computed once and shared by every metric.

A metric that needs phase congruency or gradients takes the ``features`` argument and asks it,
instead of computing them itself::

    pc = features.phase_congruency(fused, preset="liu2007")

Entries are keyed by the image content (a hash of its bytes, shape and dtype), the feature name and
its parameters, so the sources' features are computed once per sample however many algorithms and
metrics use them. A feature of several images (the sources of a sample, or a source and a fused
image) is keyed by a tuple of them. With ``directory`` set, results are also kept on disk, keyed
additionally by the fusebench version, and reused across runs.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import pickle
import warnings
import weakref
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import OutputError
from ..images import check_image, read_only, write_bytes

# The feature cache's content hash: SHA-1 hashes a 768 × 576 float64 image 2–2.5× faster than
# BLAKE2b where the processor has SHA instructions (x86 since about 2017–2021, ARMv8) and about as
# fast elsewhere. The run plan's keys, which must stay the same across versions, keep BLAKE2b.
CACHE_DIGEST = "sha1"


def image_digest(image: np.ndarray, algorithm: str = "blake2b") -> str:
    """Content hash of an array (values, shape and dtype).

    ``algorithm`` is a :mod:`hashlib` name; ``"blake2b"`` (16 bytes, the run plan's keys) or
    :data:`CACHE_DIGEST` (the feature cache's).
    """
    array = np.ascontiguousarray(image)
    data = array.view(np.uint8)
    digest = (
        hashlib.blake2b(data, digest_size=16)
        if algorithm == "blake2b"
        else hashlib.new(algorithm, data)
    )
    digest.update(repr((array.shape, array.dtype.str)).encode())
    return digest.hexdigest()


def frozen(value: Any, inputs: tuple[Any, ...] = ()) -> Any:
    """A computed feature made read-only, as the cache hands it to every metric that asks.

    Its arrays, and those of the tuples, lists, dicts and dataclasses it is made of, are marked
    non-writeable in place (they are the computation's own); an array that is one of ``inputs``
    (a feature that is its image itself) is replaced by a read-only view instead, so the caller's
    array stays writeable. Other objects are returned as they are.
    """
    if isinstance(value, np.ndarray):
        if any(value is image for image in inputs):
            return read_only(value)
        value.flags.writeable = False
        return value
    if isinstance(value, tuple):
        items = [frozen(item, inputs) for item in value]
        return type(value)(*items) if hasattr(value, "_fields") else tuple(items)
    if isinstance(value, list):
        return [frozen(item, inputs) for item in value]
    if isinstance(value, dict):
        return {key: frozen(item, inputs) for key, item in value.items()}
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        for entry in dataclasses.fields(value):
            item = getattr(value, entry.name)
            made = frozen(item, inputs)
            if made is not item:  # object.__setattr__: frozen dataclasses too
                object.__setattr__(value, entry.name, made)
    return value


class FeatureCache:
    """Per-image features, computed on first request and reused afterwards.

    Parameters
    ----------
    directory : str or path-like, optional
        Also store features on disk here (pickles named by a hash of image, feature, parameters
        and fusebench version), so later runs reuse them. A feature that cannot be written
        there is computed all the same, with a :class:`RuntimeWarning`.

    Attributes
    ----------
    computed : collections.Counter
        How many times each feature was actually computed (not served from the cache).
    """

    def __init__(self, directory: str | os.PathLike | None = None):
        self.directory = Path(directory) if directory is not None else None
        self.computed: Counter[str] = Counter()
        self._memory: dict[str, Any] = {}
        # Hashing a 768×576 image costs a few ms and metrics look the same arrays up many times,
        # so digests are remembered per array object (arrays given to the cache must not change).
        self._digests: dict[int, tuple[weakref.ref, str]] = {}
        # the same for the arrays that passed check_image as they are (a sample's sources)
        self._checked: dict[int, weakref.ref] = {}
        # one read-only view per writeable array handed out, so that its digest is remembered too
        self._views: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def digest(self, image: np.ndarray) -> str:
        """:func:`image_digest` of ``image`` (:data:`CACHE_DIGEST`), remembered while it lives."""
        known = self._digests.get(id(image))
        if known is not None and known[0]() is image:
            return known[1]
        value = image_digest(image, CACHE_DIGEST)
        try:
            reference = weakref.ref(image)
        except TypeError:  # not weak-referenceable (e.g. a list): just do not remember
            return value
        self._digests[id(image)] = (reference, value)
        return value

    def checked_image(self, image: np.ndarray, name: str) -> np.ndarray:
        """:func:`fusebench.images.check_image` of ``image``, once per array object, read-only.

        An array that passes unchanged (float64) is remembered while it lives, so a sample's
        sources are validated once however many metrics and fused images score them; like every
        array given to the cache, it must not change afterwards. The result is
        :meth:`read_only`: what metrics are handed.
        """
        known = self._checked.get(id(image))
        if known is not None and known() is image:
            return self.read_only(image)
        checked = check_image(image, name)
        if checked is not image:  # a converted copy, made anew on every call: not remembered
            return read_only(checked)
        try:
            self._checked[id(image)] = weakref.ref(image)
        except TypeError:  # not weak-referenceable: just do not remember
            pass
        return self.read_only(image)

    def read_only(self, image: np.ndarray) -> np.ndarray:
        """``image`` if it is read-only, else one read-only view of it per array object.

        Handing a metric the same view for the same array means its features are hashed once; a
        writeable array given here is kept alive with the cache (as its features are).
        """
        if not image.flags.writeable:
            return image
        known = self._views.get(id(image))
        if known is not None and known[0] is image:
            return known[1]
        view = read_only(image)
        self._views[id(image)] = (image, view)
        return view

    def get(
        self, feature: str, compute: Callable[..., Any], image: np.ndarray | tuple, **params: Any
    ) -> Any:
        """``compute(image, **params)``, cached under ``feature`` and the image content.

        Parameters
        ----------
        feature : str
            Name of the feature (part of the key).
        compute : callable
            ``compute(image, **params)``; its result is made read-only (:func:`frozen`) and
            shared by every caller.
        image : ndarray or tuple of ndarray
            The image described, or a tuple of images (keyed by each one's digest, so the
            tuple's arrays are neither stacked nor hashed again), passed to ``compute`` as given.
        **params
            Parameters of the feature (part of the key; must be JSON-serialisable).
        """
        return self._get(feature, compute, image, params, persist=True)

    def view(
        self, feature: str, compute: Callable[..., Any], image: np.ndarray, **params: Any
    ) -> np.ndarray:
        """A derived image (a channel, a grey reduction) of ``image``, one array object per content.

        Like :meth:`get`, but kept in memory only (reading an image back from disk costs more than
        deriving it) and returned read-only. Metrics key their features by the arrays they are
        given, so handing them the same array object for the same content means each view is
        hashed once, not on every call that slices it again.

        Parameters
        ----------
        feature : str
            Name of the view (part of the key), e.g. ``"channel"``.
        compute : callable
            ``compute(image, **params)`` returning an ndarray.
        image : ndarray
            The image the view is taken of.
        **params
            Parameters of the view (part of the key; JSON-serialisable), e.g. ``index=1``.

        Returns
        -------
        ndarray
            C-contiguous and read-only.
        """

        def derive(source: np.ndarray, **kwargs: Any) -> np.ndarray:
            array = np.ascontiguousarray(compute(source, **kwargs))
            if array is source:  # never freeze the caller's own array
                array = array.view()
            array.setflags(write=False)
            return array

        return self._get(feature, derive, image, params, persist=False)

    def _get(
        self,
        feature: str,
        compute: Callable[..., Any],
        image: np.ndarray | tuple,
        params: dict[str, Any],
        persist: bool,
    ) -> Any:
        from .. import __version__

        content = (
            [self.digest(part) for part in image]
            if isinstance(image, tuple)
            else self.digest(image)
        )
        key_text = json.dumps([feature, content, params, __version__], sort_keys=True, default=str)
        key = hashlib.blake2b(key_text.encode(), digest_size=16).hexdigest()
        if key in self._memory:
            return self._memory[key]
        value = self._load(key) if persist else None
        if value is None:
            value = compute(image, **params)
            self.computed[feature] += 1
            if persist:
                self._store(key, value)
        # every metric that asks gets this very object: none may change it for the others
        value = frozen(value, image if isinstance(image, tuple) else (image,))
        self._memory[key] = value
        return value

    def phase_congruency(
        self,
        image: np.ndarray,
        preset: str = "liu2007",
        lowpass_grid: str = "filters",
        **params: Any,
    ):
        """Phase congruency of ``image`` (see :func:`fusebench.phase_congruency`), cached.

        The low-pass grid is always part of the key, so callers that leave it at its default
        share the entries of those that name it.
        """
        from .phase_congruency import phase_congruency

        return self.get(
            "phase_congruency",
            phase_congruency,
            image,
            preset=preset,
            lowpass_grid=lowpass_grid,
            **params,
        )

    def clear(self) -> None:
        """Forget the in-memory entries (the disk cache stays)."""
        self._memory.clear()
        self._digests.clear()
        self._checked.clear()
        self._views.clear()

    def _load(self, key: str) -> Any:
        if self.directory is None:
            return None
        path = self.directory / f"{key}.pkl"
        try:
            with open(path, "rb") as handle:
                return pickle.load(handle)
        except FileNotFoundError:
            return None
        except Exception:  # damaged or written by an incompatible version: recompute
            return None

    def _store(self, key: str, value: Any) -> None:
        if self.directory is None:
            return
        content = pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL)
        try:
            write_bytes(self.directory / f"{key}.pkl", content)
        except OutputError as exc:  # a cache that cannot be written only saves nothing
            warnings.warn(f"feature cache: {exc}", RuntimeWarning, stacklevel=2)
