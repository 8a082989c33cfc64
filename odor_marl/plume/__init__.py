"""The plume world: Farrell et al. (2002) wind and filament (puff) odour model, batched over worlds."""

from odor_marl.plume.bank import BankPlume, write_bank
from odor_marl.plume.config import PlumeConfig
from odor_marl.plume.factory import allow_imports, make_plume, register_plume
from odor_marl.plume.filament import FilamentPlume
from odor_marl.plume.gaussian import GaussianPlume
from odor_marl.plume.protocol import PlumeModel
from odor_marl.plume.recorded import RecordedPlume

__all__ = ["BankPlume", "FilamentPlume", "GaussianPlume", "PlumeConfig", "PlumeModel", "RecordedPlume", "allow_imports",
           "make_plume", "register_plume", "write_bank"]  # fmt: skip
