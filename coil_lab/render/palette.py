"""The lab's colours: kept under this name for older imports; the table itself is :mod:`coil_lab.ui.palette`."""

from coil_lab.ui.palette import PALETTE

__all__ = ["PALETTE"]
