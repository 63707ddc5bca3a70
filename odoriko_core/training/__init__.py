"""Training: prepared tensors, random batches, the loop with EMA, exact resume and DDP."""

from odoriko_core.training.config import TrainConfig
from odoriko_core.training.prepared import PreparedData, load_prepared, prepare, save_prepared
from odoriko_core.training.trainer import History, Trainer, init_distributed

__all__ = [
    "History",
    "PreparedData",
    "TrainConfig",
    "Trainer",
    "init_distributed",
    "load_prepared",
    "prepare",
    "save_prepared",
]
