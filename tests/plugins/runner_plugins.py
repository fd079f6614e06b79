"""Plugins for the runner tests, imported by suites (``plugins = [this file]``) in the test
process and in every worker process. Faulty ones fail in each way the runner must survive."""

import math
import os
import time

import numpy as np

import fusebench


@fusebench.register_algorithm("t_runner_blend")
def blend(sources, weight=0.5, offset=0.0, log="", delay=0.0):
    """Weighted blend of two sources plus an offset; appends a line to ``log`` per call."""
    if log:
        with open(log, "a") as handle:
            handle.write(f"{weight}\n")
    time.sleep(delay)
    return weight * sources[0] + (1 - weight) * sources[1] + offset


@fusebench.register_algorithm("t_runner_fault")
def fault(sources, mode="raise"):
    """Fails as ``mode`` says: raise, loop, nan, shape, exit (kills its process)."""
    if mode == "raise":
        raise RuntimeError("deliberate failure")
    if mode == "loop":
        while True:
            time.sleep(0.01)
    if mode == "nan":
        return np.full(sources[0].shape, np.nan)
    if mode == "shape":
        return sources[0][:-1]
    if mode == "exit":
        os._exit(3)
    return sources[0]


@fusebench.register_metric(
    "t_runner_error",
    direction="lower",
    kind="reference",
    range=(0, math.inf),
    variants={"plain": {"scale": 1.0}, "double": {"scale": 2.0}},
)
def mean_error(fused, reference, data_range, scale=1.0):
    """Mean absolute error relative to the data range."""
    return scale * float(np.mean(np.abs(fused - reference))) / data_range


@fusebench.register_metric("t_runner_contrast", direction="higher", kind="blind")
def contrast(fused, sources, power=1.0):
    """Standard deviation of the fused image relative to the sources'."""
    return (float(np.std(fused)) / max(float(np.std(s)) for s in sources)) ** power


@fusebench.register_metric("t_runner_broken", direction="higher", kind="blind")
def broken(fused, sources, nan=False):
    """Raises, or returns NaN with ``nan=True``."""
    if nan:
        return float("nan")
    raise ValueError("metric exploded")


@fusebench.register_metric("t_runner_sleepy", direction="higher", kind="blind")
def sleepy(fused, sources, seconds=0.0):
    """The fused image's mean, after ``seconds`` of sleep (a metric that hangs)."""
    time.sleep(seconds)
    return float(np.mean(fused))


@fusebench.register_dataset("t_runner_pairs", has_reference=True)
def pairs(count=3, size=16, bits=8, seed=0):
    """Random pairs; samples with an odd index have no reference."""
    rng = np.random.default_rng(count + 1000 * seed)
    data_range = 2.0**bits - 1
    for index in range(count):
        a, b = rng.integers(0, int(data_range) + 1, (2, size, size)).astype(float)
        yield fusebench.Sample(
            f"scene/{index}",
            [a, b],
            np.maximum(a, b) if index % 2 == 0 else None,
            data_range=data_range,
        )


@fusebench.register_dataset("t_runner_candidates", has_reference=True)
def candidates(size=16, shape_error=False):
    """One reference with two ready-made candidate images and no sources."""
    reference = np.tile(np.arange(size, dtype=float) * 10, (size, 1))
    shifted = reference[:-1] if shape_error else reference + 5
    yield fusebench.Sample(
        "ref",
        [],
        reference,
        meta={"candidates": {"shifted": shifted, "flipped": reference[:, ::-1]}},
    )


@fusebench.register_algorithm("t_runner_flaky")
def flaky(sources, flag=""):
    """Fails until the file ``flag`` exists (a transient failure), then averages the sources."""
    if not os.path.exists(flag):
        raise RuntimeError("flag file missing")
    return (sources[0] + sources[1]) / 2


@fusebench.register_metric("t_runner_flaky_metric", direction="higher", kind="blind")
def flaky_metric(fused, sources, flag=""):
    """Fails until the file ``flag`` exists (a transient failure), then the fused image's mean."""
    if not os.path.exists(flag):
        raise RuntimeError("flag file missing")
    return float(np.mean(fused)) / max(float(np.mean(s)) for s in sources)


@fusebench.register_algorithm("t_runner_hang")
def hang(sources, log=""):
    """Appends its process id to ``log``, then never returns."""
    if log:
        with open(log, "a") as handle:
            handle.write(f"{os.getpid()}\n")
    while True:
        time.sleep(0.01)
