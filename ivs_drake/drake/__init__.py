"""Thin pydrake layer of ivs_drake: model loading and Drake systems around the numerical core.

Unlike :mod:`ivs_drake.core`, the modules of this package import pydrake.
"""
