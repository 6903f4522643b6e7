"""Identify a flexible link from measurements (SI units).

:func:`identify` goes from a measured free decay to a fitted :class:`~flexchain.FlexibleLink`
and a report; its steps are public too: :func:`~flexchain.identify.timeseries.fit_modes`
(frequencies and damping ratios by ERA and a damped-sinusoid fit) and
:func:`~flexchain.identify.frequencies.fit_frequencies` (Young's modulus, payload, hub inertia
from any subset of measured frequencies, with confidence intervals). Both take an
:class:`~flexchain.Arm` too (Young's modulus of its flexible parts, payload).
"""

from flexchain.identify.frequencies import FrequencyFit, IdentifiabilityWarning, fit_frequencies
from flexchain.identify.report import Identification, identify
from flexchain.identify.timeseries import ModalFit, fit_modes

__all__ = ["identify", "Identification", "fit_modes", "ModalFit", "fit_frequencies",
           "FrequencyFit", "IdentifiabilityWarning"]
