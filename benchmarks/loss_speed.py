"""The loss alone: forward + backward of monoglass3d_loss against the per-output definition
(tests/test_losses.py `_per_output_loss`, the computation before the batched path), on one
small_cpu batch of a native run, 1 thread, medians of 6 alternating repeats.

    python benchmarks/loss_speed.py     # from the repository root; reads /tmp/r24 (synthglass render --n 24 ...)
"""

import time, torch, sys, statistics
sys.path.insert(0, "tests")
torch.set_num_threads(1)
from synthglass.engine import loaders
from synthglass.engine.train_config import load_config
from synthglass.engine.losses import monoglass3d_loss
from synthglass.model import network
import importlib.util
spec = importlib.util.spec_from_file_location("tl", "tests/test_losses.py"); tl = importlib.util.module_from_spec(spec); spec.loader.exec_module(tl)
cfg = load_config("synthglass/configs/small_cpu.yaml", ["data.sources.0.root=/tmp/r24"])
splits = loaders.build_splits(cfg.data, "x"); mix = loaders.training_mixture(cfg.data, splits, 0, "x"); mix.set_epoch(0)
batch = loaders.collate([mix[i] for i in range(8)])
model = network.MonoGlass3D(cfg.model.resolved())
out = model(batch["image"])
def leaf(x):
    return [leaf(i) for i in x] if isinstance(x, list) else x.detach().requires_grad_()
out = {k: leaf(v) for k, v in out.items()}
ts = {"new": [], "old": []}
for rep in range(6):
    for name, fn in (("old", tl._per_output_loss), ("new", monoglass3d_loss)):
        t = time.perf_counter(); l = fn(out, batch, cfg.loss); l["total"].backward(); ts[name].append(time.perf_counter() - t)
print({k: round(statistics.median(v) * 1000) for k, v in ts.items()})
