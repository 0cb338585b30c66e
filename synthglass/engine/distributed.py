"""torch.distributed plumbing: one process per device under `torchrun`, or a single process.

`torchrun --nproc-per-node N -m synthglass train ...` sets RANK, WORLD_SIZE and LOCAL_RANK; the
process group uses NCCL on GPUs and gloo on CPU. Without those variables everything here is a
no-op over a single process, so the same code path trains on a laptop and on a cluster.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import torch
import torch.distributed as dist

from synthglass.errors import UserError


@dataclass(frozen=True)
class Context:
    """Where this process runs: its rank among `world_size` processes and its device."""

    rank: int
    world_size: int
    local_rank: int
    local_world_size: int
    device: torch.device

    @property
    def is_main(self) -> bool:
        return self.rank == 0

    @property
    def distributed(self) -> bool:
        return self.world_size > 1


def _env_int(name: str, default: int) -> int:
    value = os.environ.get(name)
    if value is None:
        return default
    try:
        return int(value)
    except ValueError:
        raise UserError(f"environment variable {name}={value!r} is not an integer") from None


def setup(device: str = "auto") -> Context:
    """Join the process group when launched by torchrun, pick the device, return the Context.

    device: "auto" (the local rank's GPU when CUDA is available, else CPU), "cpu" or "cuda".
    """
    if device not in ("auto", "cpu", "cuda"):
        raise UserError(f"--device {device}: allowed auto, cpu, cuda")
    if device == "cuda" and not torch.cuda.is_available():
        raise UserError("--device cuda: no CUDA GPU is available to torch")
    world_size = _env_int("WORLD_SIZE", 1)
    rank = _env_int("RANK", 0)
    local_rank = _env_int("LOCAL_RANK", 0)
    local_world_size = _env_int("LOCAL_WORLD_SIZE", world_size)
    use_cuda = device == "cuda" or (device == "auto" and torch.cuda.is_available())
    if use_cuda:
        if local_rank >= torch.cuda.device_count():
            raise UserError(f"local rank {local_rank} has no GPU ({torch.cuda.device_count()} visible)")
        torch.cuda.set_device(local_rank)
        chosen = torch.device("cuda", local_rank)
    else:
        chosen = torch.device("cpu")
    if world_size > 1 and not dist.is_initialized():
        dist.init_process_group(backend="nccl" if use_cuda else "gloo")
    return Context(rank, world_size, local_rank, local_world_size, chosen)


def cleanup(context: Context) -> None:
    if context.distributed and dist.is_initialized():
        dist.destroy_process_group()


def default_threads(context: Context) -> int:
    """All cores shared among the processes of this machine (at least one each)."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return max(1, cores // max(context.local_world_size, 1))


def all_sum(values: torch.Tensor, context: Context) -> torch.Tensor:
    """Element-wise sum over processes (a copy; the input is untouched)."""
    values = values.detach().clone()
    if context.distributed:
        dist.all_reduce(values, op=dist.ReduceOp.SUM)
    return values


def all_min(value: torch.Tensor, context: Context) -> torch.Tensor:
    """Element-wise minimum over processes (a copy)."""
    value = value.detach().clone()
    if context.distributed:
        dist.all_reduce(value, op=dist.ReduceOp.MIN)
    return value


def gather_objects(obj, context: Context) -> list:
    """Every process's `obj` (picklable, produced by this code), in rank order."""
    if not context.distributed:
        return [obj]
    gathered = [None] * context.world_size
    dist.all_gather_object(gathered, obj)
    return gathered


def barrier(context: Context) -> None:
    if context.distributed:
        dist.barrier()
