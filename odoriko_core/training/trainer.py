"""The training loop: t2m, m2d and v2m mixed in one run, AdamW + EMA, exact resume, optional DDP.

Determinism is by construction: step s draws its batch, noise, timesteps and dropout from generators
seeded with (seed, s), and the checkpoint stores weights, EMA weights and the optimizer state, so a run
resumed from step k continues exactly as if it had never stopped. Under `torchrun` each rank builds
the same global batch and trains on its own share; DDP averages the gradients.

The step, the EMA, saving and resuming live in one class on purpose: exact resume depends on every one
of them agreeing about the state, and `tests/test_training.py` checks them together.
"""

from __future__ import annotations

import json
import logging
import math
import os
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import torch
import torch.distributed as dist
from safetensors.torch import load_file, save_file
from torch import nn

from odoriko_core.checkpoint import Checkpoint, save_checkpoint
from odoriko_core.diffusion.guidance import condition_dropout
from odoriko_core.diffusion.schedule import CosineSchedule
from odoriko_core.io import atomic_path
from odoriko_core.model.config import OdorikoConfig
from odoriko_core.model.odoriko import OdorikoModel
from odoriko_core.training.batching import Batch, estimation_batch, generation_batch
from odoriko_core.training.config import TrainConfig
from odoriko_core.training.objective import TrainingObjective, foot_skeletons
from odoriko_core.training.prepared import PreparedData

logger = logging.getLogger(__name__)


@dataclass
class History:
    steps: list[int] = field(default_factory=list)
    losses: dict[str, list[float]] = field(default_factory=dict)
    seconds: list[float] = field(default_factory=list)

    def record(self, step: int, terms: dict[str, float], seconds: float) -> None:
        self.steps.append(step)
        self.seconds.append(seconds)
        for name, value in terms.items():
            self.losses.setdefault(name, []).append(value)


def learning_rate_at(step: int, config: TrainConfig) -> float:
    """The rate for the update that takes the model from `step` to `step + 1`; zero once a decay has run
    its course (`fit(until=...)` may go past `steps`)."""
    if not config.lr_decay_steps or step < config.steps - config.lr_decay_steps:
        return config.learning_rate
    return config.learning_rate * max(config.steps - step, 0) / config.lr_decay_steps


def _distributed() -> tuple[int, int]:
    if dist.is_available() and dist.is_initialized():
        return dist.get_rank(), dist.get_world_size()
    return 0, 1


def _step_generator(seed: int, step: int) -> torch.Generator:
    return torch.Generator().manual_seed(seed * 1_000_003 + step)


class Trainer:
    def __init__(
        self,
        data: PreparedData,
        *,
        model_config: OdorikoConfig,
        train_config: TrainConfig,
        out_dir: Path,
        body_model_id: str,
        device: torch.device | str = "cpu",
        smpl_dir: Path | None = None,
    ) -> None:
        """`smpl_dir` names the body files the foot term reads its skeletons from (the bundled ones if None)."""
        self.data, self.config, self.out_dir = data, train_config, Path(out_dir)
        self.model_config, self.body_model_id = model_config, body_model_id
        torch.manual_seed(train_config.seed)
        self.device = torch.device(device)
        self.model = OdorikoModel(model_config).to(self.device)
        self.ema = {name: p.detach().clone() for name, p in self.model.named_parameters()}
        self.started_from: dict[str, Any] | None = None
        """The metadata of the checkpoint a warm start loaded, carried into every checkpoint of the run so
        that a shipped checkpoint keeps its whole lineage."""
        self.objective: nn.Module = TrainingObjective(
            self.model,
            CosineSchedule(),
            shape_loss_weight=train_config.shape_loss_weight,
            velocity_loss_weight=train_config.velocity_loss_weight,
            speed_loss_weight=train_config.speed_loss_weight,
            music_high_noise_probability=train_config.music_high_noise_probability,
            low_noise_probability=train_config.low_noise_probability,
            paired_shape_weight=train_config.paired_shape_weight,
            foot_step_loss_weight=train_config.foot_step_loss_weight,
            foot_skeletons=foot_skeletons(smpl_dir).to(self.device) if train_config.foot_step_loss_weight > 0 else None,
            generation_stats=data.generation_stats,
        )
        self.rank, self.world_size = _distributed()
        if self.world_size > 1:
            # A batch without music (or without a dropped sample) leaves that adapter (or null embedding)
            # without a gradient, so DDP must look for unused parameters.
            self.objective = nn.parallel.DistributedDataParallel(
                self.objective,
                device_ids=[self.device.index] if self.device.type == "cuda" else None,
                find_unused_parameters=True,
            )
        trainable = self._trainable_parameters()
        self.frozen_layers = self._frozen_layers()
        self.optimizer = torch.optim.AdamW(
            trainable,
            lr=train_config.learning_rate,
            betas=train_config.adam_betas,
            weight_decay=train_config.weight_decay,
        )
        self.step = 0
        self.history = History()
        self.paired = train_config.paired_shape_weight > 0
        self.task_pools = (data.indices("t2m", partnered=self.paired), data.indices("m2d", partnered=self.paired))
        self.generation_pool = self.task_pools[0] + self.task_pools[1]
        if self.paired and train_config.batch_size and not self.generation_pool:
            raise ValueError("paired_shape_weight > 0 needs partners: train with --partner-corpus")
        fraction = train_config.dance_fraction
        if fraction is not None:
            if not 0.0 <= fraction <= 1.0:
                raise ValueError(f"dance_fraction must be in [0, 1], got {fraction}")
            for pool, needed, task in zip(self.task_pools, (fraction < 1, fraction > 0), ("t2m", "m2d"), strict=True):
                if needed and not pool:
                    raise ValueError(f"dance_fraction {fraction} needs {task} samples, and the data has none")
        self.estimation_pool = data.estimation_indices() if train_config.estimation_batch_size > 0 else []
        if not train_config.batch_size and not self.estimation_pool:
            raise ValueError("batch_size 0 trains the estimator alone, and the data has no estimation samples")
        for name, size in (
            ("batch_size", train_config.batch_size),
            ("estimation_batch_size", train_config.estimation_batch_size),
        ):
            if size % self.world_size:
                raise ValueError(f"{name} {size} does not split over {self.world_size} ranks")
        per_rank = train_config.estimation_batch_size // self.world_size
        batch_statistics = any(isinstance(module, nn.BatchNorm1d) for module in self.model.estimator.modules())
        if self.estimation_pool and per_rank < 2 and batch_statistics:
            raise ValueError(
                "this estimator standardises its proportions by the batch's statistics (BatchNorm), so it needs at "
                f"least 2 estimation windows per rank and step, got {per_rank}"
            )

    # --------------------------------------------------------------------------------------- one step
    def _share(self, pool: list[int], size: int, generator: torch.Generator) -> list[int]:
        """This rank's share of a global batch drawn (with replacement) from `pool`."""
        drawn = torch.randint(len(pool), (size,), generator=generator).tolist()
        return self._rank_slice([pool[i] for i in drawn])

    def _generation_share(self, generator: torch.Generator) -> list[int]:
        """This rank's share of a global generation batch, each slot a dance with `dance_fraction`; a paired
        batch draws half as many clips, and their partners fill the other half."""
        size, fraction = self.config.batch_size // (2 if self.paired else 1), self.config.dance_fraction
        if fraction is None:
            return self._share(self.generation_pool, size, generator)
        dances = (torch.rand(size, generator=generator) < fraction).tolist()
        slots = torch.rand(size, generator=generator).tolist()  # uniform position within the chosen pool
        pools = [self.task_pools[dance] for dance in dances]
        return self._rank_slice([pool[int(slot * len(pool))] for pool, slot in zip(pools, slots, strict=True)])

    def _rank_slice(self, drawn: list[int]) -> list[int]:
        per_rank = len(drawn) // self.world_size
        return drawn[self.rank * per_rank : (self.rank + 1) * per_rank]

    def train_step(self) -> dict[str, float]:
        generator = _step_generator(self.config.seed, self.step)
        torch.manual_seed(self.config.seed * 1_000_003 + self.step + self.rank)  # dropout layers
        generation = estimation = None
        if self.generation_pool and self.config.batch_size:
            indices = self._generation_share(generator)
            generation = generation_batch(
                self.data,
                indices,
                generator=generator,
                placeholder_probability=self.config.placeholder_probability,
                music_only_probability=self.config.music_only_probability,
                text_token_drop_probability=self.config.text_token_drop_probability,
                paired=self.paired,
            )
            conditions = condition_dropout(
                generation.conditions, generation.shape, p=self.config.condition_drop_probability, generator=generator
            )
            if self.paired:  # a partner loses its condition exactly when its clip does
                half = conditions.batch_size // 2
                conditions = conditions.with_drop(torch.cat((conditions.drop[:half], conditions.drop[:half])))
            generation = Batch(
                x0=generation.x0,
                frame_mask=generation.frame_mask,
                shape=generation.shape,
                conditions=conditions,
                paired=generation.paired,
            ).to(self.device)
        if self.estimation_pool:
            indices = self._share(self.estimation_pool, self.config.estimation_batch_size, generator)
            estimation = estimation_batch(
                self.data, indices, generator=generator, min_frames=self.config.estimation_min_frames
            ).to(self.device)
        self._set_train_mode()
        terms = self.objective(generation, estimation, generator)
        self.optimizer.zero_grad(set_to_none=True)
        terms["total"].backward()
        torch.nn.utils.clip_grad_norm_(self.model.parameters(), self.config.grad_clip)
        for group in self.optimizer.param_groups:
            group["lr"] = learning_rate_at(self.step, self.config)
        self.optimizer.step()
        self._update_ema()
        self.step += 1
        return {name: float(value.detach()) for name, value in terms.items()}

    def _trainable_parameters(self) -> list[nn.Parameter]:
        """Every parameter, or those under `train_only`'s prefixes with the rest frozen."""
        prefixes = self.config.train_only
        if not prefixes:
            return list(self.model.parameters())
        trainable = []
        for name, parameter in self.model.named_parameters():
            parameter.requires_grad_(name.startswith(prefixes))
            if parameter.requires_grad:
                trainable.append(parameter)
        if not trainable:
            raise ValueError(f"train_only {prefixes!r} matches no parameter of the model")
        return trainable

    def _frozen_layers(self) -> list[nn.Module]:
        """With `train_only`, the leaf layers outside its prefixes with nothing to train: they run as at
        inference (a parameter-free BatchNorm under a prefix still gathers its statistics)."""
        if not self.config.train_only:
            return []
        return [
            module
            for name, module in self.model.named_modules()
            if next(module.children(), None) is None
            and not name.startswith(self.config.train_only)
            and not any(parameter.requires_grad for parameter in module.parameters())
        ]

    def _set_train_mode(self) -> None:
        self.model.train()
        for module in self.frozen_layers:
            module.eval()

    @torch.no_grad()
    def _update_ema(self) -> None:
        decay = min(self.config.ema_decay, (1 + self.step) / (10 + self.step))
        for name, parameter in self.model.named_parameters():
            self.ema[name].lerp_(parameter.detach(), 1 - decay)

    # ------------------------------------------------------------------------------------------- loop
    def fit(self, *, until: int | None = None, max_seconds: float | None = None, show_progress: bool = True) -> History:
        """Train to step `until` (default: the config's steps), or for `max_seconds` of this session's wall
        time, whichever comes first, saving on the way and at the end."""
        from tqdm.auto import tqdm

        until = self.config.steps if until is None else until
        session_start = time.perf_counter()
        bar = tqdm(
            total=until, initial=self.step, disable=not show_progress or self.rank != 0, unit="step", dynamic_ncols=True
        )
        # Wall time accumulates across resumed sessions.
        started = time.perf_counter() - (self.history.seconds[-1] if self.history.seconds else 0.0)
        window_start, window_steps = time.perf_counter(), 0
        while self.step < until:
            terms = self.train_step()
            window_steps += 1
            if not all(math.isfinite(value) for value in terms.values()):
                raise FloatingPointError(f"non-finite loss at step {self.step}: {terms}")
            if self.step % self.config.log_every == 0 or self.step == until:
                elapsed = time.perf_counter() - window_start
                rate = window_steps / max(elapsed, 1e-9)
                samples = rate * (self.config.batch_size + self.config.estimation_batch_size)
                self.history.record(self.step, terms, time.perf_counter() - started)
                bar.set_postfix(loss=f"{terms['total']:.4f}", steps_s=f"{rate:.2f}", samples_s=f"{samples:.1f}")
                window_start, window_steps = time.perf_counter(), 0
            bar.update(1)
            out_of_time = max_seconds is not None and time.perf_counter() - session_start >= max_seconds
            if self.step % self.config.save_every == 0 or self.step == until or out_of_time:
                self.save()
            if out_of_time:
                break
        bar.close()
        return self.history

    # ------------------------------------------------------------------------------------ checkpoints
    def inference_checkpoint(self) -> Checkpoint:
        state = {name: tensor.cpu() for name, tensor in self.model.state_dict().items()}
        state.update({name: tensor.detach().cpu().clone() for name, tensor in self.ema.items()})
        return Checkpoint(
            config=self.model_config,
            state_dict=state,
            generation_stats=self.data.generation_stats,
            estimation_stats=self.data.estimation_stats,
            music_stats=self.data.music_stats,
            body_model_id=self.body_model_id,
            metadata={
                "step": self.step,
                "train_config": self.config.to_dict(),
                **({} if self.started_from is None else {"started_from": self.started_from}),
            },
        )

    def save(self) -> None:
        """The inference checkpoint (EMA weights) in out_dir/checkpoint, the resumable state beside it."""
        if self.rank != 0:
            return
        save_checkpoint(self.inference_checkpoint(), self.out_dir / "checkpoint")
        tensors = {f"model.{k}": v.cpu().contiguous() for k, v in self.model.state_dict().items()}
        tensors.update({f"ema.{k}": v.cpu().contiguous() for k, v in self.ema.items()})
        optimizer = self.optimizer.state_dict()
        for index, state in optimizer["state"].items():
            for key, value in state.items():
                tensors[f"optimizer.{index}.{key}"] = torch.as_tensor(value).cpu().clone().contiguous()
        with atomic_path(self.out_dir / "training_state.safetensors") as temporary:
            save_file(tensors, str(temporary))
        meta = {
            "step": self.step,
            "train_config": self.config.to_dict(),
            "model_config": self.model_config.to_dict(),
            "history": asdict(self.history),
            "world_size": self.world_size,
            "started_from": self.started_from,
        }
        with atomic_path(self.out_dir / "training_state.json") as temporary:
            temporary.write_text(json.dumps(meta) + "\n")

    def warm_start(self, checkpoint: Checkpoint) -> list[str]:
        """Start a new run from a trained checkpoint's weights, e.g. after a config change that widened an
        input: every tensor whose name and shape match is copied into the model and its EMA, the rest keep
        their initialisation, and those names are returned. Step, optimizer and history start afresh."""
        if self.step:
            raise ValueError("warm_start must come before training; to continue a run use resume()")
        own = self.model.state_dict()
        loaded = {k: v for k, v in checkpoint.state_dict.items() if k in own and own[k].shape == v.shape}
        self.model.load_state_dict({**own, **{k: v.to(self.device) for k, v in loaded.items()}}, strict=True)
        self.ema = {name: p.detach().clone() for name, p in self.model.named_parameters()}
        fresh = sorted(set(own) - set(loaded))
        self.started_from = dict(checkpoint.metadata)
        logger.info("warm start: %d tensors loaded, %d initialised afresh %s", len(loaded), len(fresh), fresh)
        return fresh

    def resume(self) -> bool:
        """Continue from out_dir's saved state if there is one; returns whether it did."""
        state_path = self.out_dir / "training_state.safetensors"
        meta_path = self.out_dir / "training_state.json"
        if not (state_path.is_file() and meta_path.is_file()):
            return False
        meta = json.loads(meta_path.read_text())
        if OdorikoConfig.from_dict(meta["model_config"]) != self.model_config:
            raise ValueError(f"{self.out_dir} holds a run of another model config; use a new --out")
        tensors = load_file(str(state_path), device=str(self.device))
        self.model.load_state_dict({k[6:]: v for k, v in tensors.items() if k.startswith("model.")}, strict=True)
        for name in self.ema:
            self.ema[name] = tensors[f"ema.{name}"].clone()
        optimizer = self.optimizer.state_dict()
        for index, group_param in enumerate(p for group in optimizer["param_groups"] for p in group["params"]):
            keys = [k for k in tensors if k.startswith(f"optimizer.{index}.")]
            if keys:
                optimizer["state"][group_param] = {k.split(".", 2)[2]: tensors[k] for k in keys}
        self.optimizer.load_state_dict(optimizer)
        self.step = int(meta["step"])
        self.started_from = meta.get("started_from")
        history = meta.get("history", {})
        self.history = History(
            steps=history.get("steps", []), losses=history.get("losses", {}), seconds=history.get("seconds", [])
        )
        logger.info("resumed %s at step %d", self.out_dir, self.step)
        return True


def init_distributed() -> None:
    """Join the process group torchrun describes (gloo on CPU, NCCL on GPU); a no-op for one process."""
    if int(os.environ.get("WORLD_SIZE", "1")) > 1 and not dist.is_initialized():
        dist.init_process_group(backend="nccl" if torch.cuda.is_available() else "gloo")
