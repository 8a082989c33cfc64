"""odor-marl: robotic odour-source search in a filament plume, for one robot or many."""

from odor_marl.plume import FilamentPlume, GaussianPlume, PlumeConfig, PlumeModel

__all__ = ["FilamentPlume", "GaussianPlume", "PlumeConfig", "PlumeModel"]
__version__ = "0.1.0"
