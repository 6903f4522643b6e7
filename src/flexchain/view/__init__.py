"""Showing results: the meshcat browser view (:mod:`~flexchain.view.viewer`) and matplotlib
figures (:mod:`~flexchain.view.plots`)."""

from flexchain.view.viewer import Viewer

__all__ = ["Viewer"]
