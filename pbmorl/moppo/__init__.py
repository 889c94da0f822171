"""Population-batched multi-objective PPO (PGMORL's MOPPO) on the batched simulator."""

from pbmorl.moppo.config import MOPPOConfig, config_from_dict
from pbmorl.moppo.population import MOPPO, IterationResult, MOPPODivergedError

__all__ = ["MOPPO", "MOPPOConfig", "IterationResult", "MOPPODivergedError", "config_from_dict"]
