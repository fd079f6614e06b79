"""What a run records about the software and machine it ran on."""

from __future__ import annotations

import os
import platform
import socket
import sys
from importlib import metadata
from typing import Any

from .. import __version__, fft

# distributions whose versions can change results or speed
DEPENDENCIES = (
    "numpy",
    "scipy",
    "scikit-image",
    "PyWavelets",
    "pyrtools",
    "pandas",
    "Pillow",
    "pypng",
    "tifffile",
    "imageio",
    "distributed",
)


def provenance() -> dict[str, Any]:
    """Fusebench and dependency versions, FFT backend, Python, platform, host and CPU count."""
    versions: dict[str, str | None] = {}
    for name in DEPENDENCIES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return {
        "fusebench": __version__,
        "dependencies": versions,
        "fft": fft.backend_record(),
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "machine": platform.machine(),
        "host": socket.gethostname(),
        "cpus": len(os.sched_getaffinity(0))
        if hasattr(os, "sched_getaffinity")
        else os.cpu_count(),
        "command": sys.argv,
    }
