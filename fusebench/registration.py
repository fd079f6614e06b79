"""Deprecated location: the registration pipeline is :mod:`fusebench.applications.registration`."""

from ._moved import moved_names

__getattr__ = moved_names(__name__, "fusebench.applications.registration")
