"""Population-batched multi-objective PPO (PGMORL's MOPPO) on the batched simulator."""

from pbmorl.core.moppo.config import MOPPOConfig, WithMOPPO, config_from_dict
from pbmorl.core.moppo.population import MOPPO
from pbmorl.core.moppo.results import IterationResult, MOPPODivergedError, Rollout
from pbmorl.core.moppo.update import TransitionBatch, UpdateStats

__all__ = ["MOPPO", "MOPPOConfig", "IterationResult", "MOPPODivergedError", "WithMOPPO",
           "config_from_dict", "Rollout", "TransitionBatch", "UpdateStats"]
