"""Plugins that break the plugin contract, for ``test_plugin_isolation.py``: they write into what
they are handed, return complex values, or yield bad samples. Suites import this file by path, so
that worker processes register them too."""

import numpy as np

import fusebench
from fusebench.metrics.gradient import gradients

WRITES = ("setitem", "iadd", "out", "sort")


def overwrite(array, how="setitem"):
    """Zero (or sort) ``array`` in place, in one of the ways numpy offers."""
    if how == "setitem":
        array[...] = 0
    elif how == "iadd":
        array *= 0
    elif how == "out":
        np.multiply(array, 0, out=array)
    elif how == "sort":
        array.sort()


@fusebench.register_algorithm("t_iso_overwrite", choices={"how": WRITES})
def overwrite_sources(sources, how="setitem"):
    """Overwrites its first source in place, then averages the sources."""
    overwrite(sources[0], how)
    return (sources[0] + sources[1]) / 2


@fusebench.register_algorithm("t_iso_complex")
def complex_result(sources, imaginary=1.0):
    """The average of the sources plus ``imaginary``·i (complex even when it is 0)."""
    return (sources[0] + sources[1]) / 2 + imaginary * 1j


@fusebench.register_algorithm("t_iso_first")
def first_source(sources):
    """The first source itself, not a copy."""
    return sources[0]


@fusebench.register_metric("t_iso_overwrite_fused", direction="higher", kind="fused")
def overwrite_fused(fused, how="setitem"):
    """Overwrites the fused image in place; returns its mean before."""
    mean = float(np.mean(fused))
    overwrite(fused, how)
    return mean


@fusebench.register_metric("t_iso_overwrite_sources", direction="higher", kind="blind")
def overwrite_sources_metric(fused, sources):
    """Overwrites the first source in place."""
    overwrite(sources[0])
    return 0.0


@fusebench.register_metric("t_iso_overwrite_reference", direction="higher", kind="reference")
def overwrite_reference(fused, reference):
    """Overwrites the reference in place."""
    overwrite(reference)
    return 0.0


@fusebench.register_metric("t_iso_overwrite_feature", direction="higher", kind="blind")
def overwrite_feature(fused, sources, features):
    """Zeroes the cached Sobel gradients of the first source, which qabf uses too."""
    gradients(features, sources[0]).magnitude[...] = 0
    return 0.0


@fusebench.register_metric("t_iso_complex_metric", direction="higher", kind="fused")
def complex_metric(fused, imaginary=0.0, form="python"):
    """The fused image's mean as a complex number: Python's, numpy's (``form``) or a 0-d array."""
    value = complex(float(np.mean(fused)), imaginary)
    forms = {"python": complex, "complex64": np.complex64, "complex128": np.complex128}
    return np.asarray(value) if form == "array" else forms[form](value)


@fusebench.register_dataset("t_iso_pairs", has_reference=True)
def pairs(count=3, size=16, fail_at=-1, duplicate="", yield_junk=False):
    """Random pairs with a reference; raises at sample ``fail_at``, repeats id ``duplicate``."""
    rng = np.random.default_rng(count)
    for index in range(count):
        if index == fail_at:
            raise RuntimeError(f"sample {index} is unreadable")
        if yield_junk:
            yield {"id": str(index)}
            continue
        a, b = rng.integers(0, 256, (2, size, size)).astype(float)
        sample_id = duplicate if duplicate and index > 0 else f"pair/{index}"
        yield fusebench.Sample(sample_id, [a, b], np.maximum(a, b))
