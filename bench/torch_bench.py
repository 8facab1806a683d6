#!/usr/bin/python3
"""PyTorch CPU side of bench/nn_bench.cc: loads the C++ artifact's weights
(base64 float32, row-major, same tensor names) into the reference network of
tests/common/eval/torch_reference.py and times inference (correction
condition) and training epochs. Prints JSON: medians in seconds.

  /usr/bin/python3 bench/torch_bench.py --model M.json --threads 1 \
      --batches 1,256 --train-samples 4096 --repeats 7
"""
import argparse
import base64
import json
import os
import statistics
import sys
import time

import numpy as np
import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "common", "eval"))
from torch_reference import Grace, loss_of  # noqa: E402


def load(path):
    with open(path) as f:
        art = json.load(f)
    arch = art["architecture"]
    model = Grace(arch["slots"], explanations=arch["explanations"], branch=arch["branch_width"],
                  encoder=tuple(arch["encoder"]), latent=arch["latent"], decoder=tuple(arch["decoder"]))
    state = model.state_dict()
    for t in art["weights"]["tensors"]:
        arr = np.frombuffer(base64.b64decode(t["data"]), dtype="<f4").reshape(t["shape"])
        name = t["name"]
        target = state[name]
        state[name] = torch.from_numpy(arr.copy()).reshape(target.shape)
    model.load_state_dict(state)
    return model, arch


def timed(fn, min_time=0.2):
    # Iterations per repeat so one repeat lasts ~min_time; returns s/iter.
    fn()
    n, t = 1, 0.0
    while True:
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        t = time.perf_counter() - t0
        if t >= min_time:
            return t / n
        n *= 2


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", required=True)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--batches", default="1,256")
    ap.add_argument("--train-samples", type=int, default=4096)
    ap.add_argument("--train-epochs", type=int, default=1)
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    model, arch = load(args.model)
    model.eval()
    slots = arch["slots"]
    out = {"torch": torch.__version__, "threads": torch.get_num_threads(), "infer": {}, "check": {}}
    g = torch.Generator().manual_seed(0)
    for b in [int(x) for x in args.batches.split(",")]:
        cond = torch.zeros(b, 1)
        s = torch.rand(b, slots, generator=g)
        e = torch.rand(b, 7, generator=g)

        def infer():
            with torch.inference_mode():
                return model(cond, s, e)

        out["infer"][str(b)] = statistics.median(timed(infer) for _ in range(args.repeats))
    # Same-weights check: outputs for a fixed input, compared by the C++ side.
    x = torch.linspace(0, 1, slots).reshape(1, slots)
    with torch.inference_mode():
        sp, ep = model(torch.zeros(1, 1), x, torch.full((1, 7), 0.5))
    out["check"] = {"scores": sp.ravel().tolist(), "explanations": ep.ravel().tolist() if ep is not None else []}
    # Training: epochs of shuffled batches of 32 (no validation pass), on
    # random data of the C++ side's shape; fresh optimiser per repeat.
    n = args.train_samples
    data = (torch.randint(0, 2, (n, 1), generator=g).float(), torch.rand(n, slots, generator=g),
            torch.rand(n, 7, generator=g), torch.rand(n, slots, generator=g), torch.rand(n, 7, generator=g))
    model.train()
    times = []
    for _ in range(args.repeats):
        opt = torch.optim.Adam(model.parameters(), lr=1e-3, betas=(0.9, 0.999), weight_decay=1e-8)
        t0 = time.perf_counter()
        for _ in range(args.train_epochs):
            perm = torch.randperm(n, generator=g)
            for start in range(0, n, 32):
                idx = perm[start:start + 32]
                opt.zero_grad()
                loss = loss_of(model, tuple(t[idx] for t in data))
                loss.backward()
                opt.step()
        times.append((time.perf_counter() - t0) / args.train_epochs)
    out["train_epoch"] = statistics.median(times)
    out["train_samples"] = n
    print(json.dumps(out))


if __name__ == "__main__":
    main()
