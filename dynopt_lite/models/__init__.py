"""Models: equations of motion as residuals (see :mod:`dynopt_lite.models.base`)."""

from .base import Model
from .oscillator import Oscillator, oscillator_exact

__all__ = ["Model", "Oscillator", "oscillator_exact"]
