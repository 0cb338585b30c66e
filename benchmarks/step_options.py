"""Model step with options, beside the encoder alone, in one process (an exploratory loop).

    python benchmarks/step_options.py THREADS MODE    # MODE: eager, cl (channels_last), compile

small-cnn (cnn_grid 7) at 112 x 84, batch 8: forward + backward of the sum of its outputs' means +
fused AdamW, and the encoder alone (timm resnet18d at channels 32-256) likewise; prints the
first step's seconds and the medians of 8 alternating steps."""

import time, torch, statistics, sys, timm
from synthglass.model import network
from synthglass.engine.losses import monoglass3d_loss, LossConfig
threads = int(sys.argv[1]); mode = sys.argv[2]
torch.set_num_threads(threads)
torch.manual_seed(0)
cfg = network.small_cnn_config(cnn_grid=7)
model = network.MonoGlass3D(cfg).train()
x = torch.rand(8, 3, 84, 112)
if mode == "cl":
    model = model.to(memory_format=torch.channels_last); x = x.contiguous(memory_format=torch.channels_last)
fwd = model
if mode == "compile":
    fwd = torch.compile(model)
opt = torch.optim.AdamW(model.parameters(), fused=True)
enc = timm.create_model("resnet18d", pretrained=False, features_only=True, out_indices=(2,3,4), channels=(32,64,128,256))
eopt = torch.optim.AdamW(enc.parameters(), fused=True)
def step():
    out = fwd(x)
    loss = out["seg_logits"].mean() + out["plane"].mean() + sum(o.mean() for o in out["stage_seg_logits"] + out["stage_plane"] + out["stage_centerness_logits"])
    loss.backward(); opt.step(); opt.zero_grad()
def estep():
    l = sum(f.mean() for f in enc(x)); l.backward(); eopt.step(); eopt.zero_grad()
t = time.perf_counter(); step(); print("first step", round(time.perf_counter()-t, 1), flush=True)
m, e = [], []
for i in range(8):
    t = time.perf_counter(); step(); m.append(time.perf_counter()-t)
    t = time.perf_counter(); estep(); e.append(time.perf_counter()-t)
print(threads, mode, "model ms", round(statistics.median(m)*1000), "encoder ms", round(statistics.median(e)*1000), "ratio enc/model", round(statistics.median(e)/statistics.median(m), 2))
