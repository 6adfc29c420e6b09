"""Word wrapping: kept under this name for older imports; it lives in :mod:`coil_lab.ui.text`."""

from coil_lab.ui.text import wrap_text

__all__ = ["wrap_text"]
