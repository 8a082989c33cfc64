"""The plume world: Farrell et al. (2002) wind and filament (puff) odour model, batched over worlds."""

from odor_marl.plume.config import PlumeConfig
from odor_marl.plume.filament import FilamentPlume
from odor_marl.plume.gaussian import GaussianPlume
from odor_marl.plume.protocol import PlumeModel

__all__ = ["FilamentPlume", "GaussianPlume", "PlumeConfig", "PlumeModel"]
