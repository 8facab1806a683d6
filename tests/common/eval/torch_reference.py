#!/usr/bin/python3
"""PyTorch reference of the GRACE autoencoder (docs/METHOD.md 1.4), for parity with
the C++ implementation in common/ml/nn.

Same spec, same folds, independent code and random numbers:
  /usr/bin/python3 tests/common/eval/torch_reference.py --folds FOLDS.csv \
      [--variant grace|grace+n|ae|dae] [--cpp-json EVAL.json] [--json OUT.json]

FOLDS.csv comes from `grace eval scores ... --export-folds FOLDS.csv` (one
row per annotation: scene_id, outer, inner_0..inner_4, llm_*, human_*,
label_*). For outer fold k: test = rows with outer == k, validation = rows
with inner_k == 0, training = the rest; the C++ side uses the same split.
With --cpp-json (the --json of the same `grace eval scores` run) the script
compares RMSE and PCC and exits 1 when either differs by more than 0.02.

The network (module names match the C++ artifact tensors, so
bench/torch_bench.py can load C++ weights):
  score_branch.0: Linear(slots, 64) + ReLU     expl_branch.0: Linear(7, 64) + ReLU
  encoder: Linear(1+64+64, 256) ReLU, Linear(256, 64) ReLU, Linear(64, 32) ReLU
  decoder: Linear(1+32, 64) ReLU, Linear(64, 256) ReLU
  score_head.0: Linear(256, slots) + sigmoid    expl_head.0: Linear(256, 7) + sigmoid
Loss 0.6 MSE + 0.4 BCE; Adam(lr 1e-3, betas (0.9, 0.999), weight_decay 1e-8);
ReduceLROnPlateau(factor 0.3, patience 10); batch 32; <= 200 epochs; early stop
after 20 epochs without improvement > 1e-4; best validation epoch restored.
"""
import argparse
import csv
import json
import math
import sys
import time

import numpy as np
import torch
from torch import nn


class Grace(nn.Module):
    def __init__(self, slots, explanations=True, branch=64, encoder=(256, 64), latent=32, decoder=(64, 256)):
        super().__init__()
        self.explanations = explanations
        c = 1 if explanations else 0
        self.score_branch = nn.Sequential(nn.Linear(slots, branch))
        if explanations:
            self.expl_branch = nn.Sequential(nn.Linear(7, branch))
        widths = [c + branch + (branch if explanations else 0), *encoder, latent]
        self.encoder = nn.Sequential(*[nn.Linear(widths[i], widths[i + 1]) for i in range(len(widths) - 1)])
        widths = [c + latent, *decoder]
        self.decoder = nn.Sequential(*[nn.Linear(widths[i], widths[i + 1]) for i in range(len(widths) - 1)])
        self.score_head = nn.Sequential(nn.Linear(decoder[-1], slots))
        if explanations:
            self.expl_head = nn.Sequential(nn.Linear(decoder[-1], 7))

    @staticmethod
    def _stack(seq, x):
        for layer in seq:
            x = torch.relu(layer(x))
        return x

    def forward(self, cond, s, e):
        hs = torch.relu(self.score_branch[0](s))
        if self.explanations:
            he = torch.relu(self.expl_branch[0](e))
            h = self._stack(self.encoder, torch.cat([cond, hs, he], dim=1))
            hd = self._stack(self.decoder, torch.cat([cond, h], dim=1))
            return torch.sigmoid(self.score_head[0](hd)), torch.sigmoid(self.expl_head[0](hd))
        h = self._stack(self.encoder, hs)
        hd = self._stack(self.decoder, h)
        return torch.sigmoid(self.score_head[0](hd)), None


def salt_and_pepper(x, p, gen):
    hit = torch.rand(x.shape, generator=gen) < p
    val = (torch.rand(x.shape, generator=gen) < 0.5).float()
    return torch.where(hit, val, x)


def read_folds(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    head = rows[0].keys()
    slots = sum(1 for h in head if h.startswith("llm_"))
    k = sum(1 for h in head if h.startswith("inner_"))
    g = lambda prefix, n: np.array([[float(r[f"{prefix}_{i + 1}"]) for i in range(n)] for r in rows], dtype=np.float32)
    return {
        "slots": slots,
        "folds": k,
        "outer": np.array([int(r["outer"]) for r in rows]),
        "inner": np.array([[int(r[f"inner_{j}"]) for j in range(k)] for r in rows]),
        "llm": (g("llm", slots) - 1) / 4,
        "human": (g("human", slots) - 1) / 4,
        "labels": g("label", 7),
    }


def samples(d, idx, explanations, both=True):
    llm, human, labels = d["llm"][idx], d["human"][idx], d["labels"][idx]
    n = len(idx)
    if not explanations:
        t = lambda a: torch.from_numpy(np.ascontiguousarray(a))
        return t(np.zeros((n, 1), np.float32)), t(llm), t(np.full((n, 7), 0.5, np.float32)), t(human), t(labels)
    conds = [0, 1] if both else [0]
    cond = np.concatenate([np.full((n, 1), c, np.float32) for c in conds])
    s_in = np.concatenate([llm if c == 0 else human for c in conds])
    e_in = np.concatenate([labels if c == 0 else np.full_like(labels, 0.5) for c in conds])
    s_t = np.concatenate([human for _ in conds])
    e_t = np.concatenate([labels for _ in conds])
    return tuple(torch.from_numpy(np.ascontiguousarray(a)) for a in (cond, s_in, e_in, s_t, e_t))


def loss_of(model, batch, alpha=0.6):
    cond, s, e, st, et = batch
    sp, ep = model(cond, s, e)
    mse = nn.functional.mse_loss(sp, st)
    if ep is None:
        return mse
    return alpha * mse + (1 - alpha) * nn.functional.binary_cross_entropy(ep, et)


def train(model, tr, va, noise, seed, max_epochs=200, batch=32):
    gen = torch.Generator().manual_seed(seed)
    opt = torch.optim.Adam(model.parameters(), lr=1e-3, betas=(0.9, 0.999), weight_decay=1e-8)
    sched = torch.optim.lr_scheduler.ReduceLROnPlateau(opt, mode="min", factor=0.3, patience=10)
    best, best_state, bad, epochs, best_epoch = math.inf, None, 0, 0, 0
    n = tr[0].shape[0]
    for epoch in range(1, max_epochs + 1):
        model.train()
        perm = torch.randperm(n, generator=gen)
        for start in range(0, n, batch):
            idx = perm[start:start + batch]
            cond, s, e, st, et = (t[idx] for t in tr)
            if noise > 0:
                if model.explanations:
                    corr = cond < 0.5
                    s = torch.where(corr, salt_and_pepper(s, noise, gen), s)
                    e = torch.where(~corr, salt_and_pepper(e, noise, gen), e)
                else:
                    s = salt_and_pepper(s, noise, gen)
            opt.zero_grad()
            loss = loss_of(model, (cond, s, e, st, et))
            loss.backward()
            opt.step()
        model.eval()
        with torch.no_grad():
            val = loss_of(model, va).item()
        epochs = epoch
        if val < best - 1e-4:
            best, bad, best_epoch = val, 0, epoch
            best_state = {k: v.clone() for k, v in model.state_dict().items()}
        else:
            bad += 1
        sched.step(val)
        if bad >= 20:
            break
    model.load_state_dict(best_state)
    return epochs, best_epoch


def pearson(a, b):
    return float(np.corrcoef(a, b)[0, 1])


def ccc(a, b):
    ma, mb = a.mean(), b.mean()
    cov = ((a - ma) * (b - mb)).mean()
    return float(2 * cov / (a.var() + b.var() + (ma - mb) ** 2))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--folds", required=True)
    ap.add_argument("--variant", default="grace", choices=["grace", "grace+n", "ae", "dae"])
    ap.add_argument("--cpp-json", help="grace eval scores --json output of the same run, to compare")
    ap.add_argument("--json", help="write the results here")
    ap.add_argument("--max-epochs", type=int, default=200)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    d = read_folds(args.folds)
    expl = args.variant in ("grace", "grace+n")
    noise = 0.2 if args.variant in ("grace+n", "dae") else 0.0
    truth, pred, fold_rmse, details = [], [], [], []
    t0 = time.time()
    for k in range(d["folds"]):
        test = np.where(d["outer"] == k)[0]
        val = np.where(d["inner"][:, k] == 0)[0]
        tr = np.where((d["outer"] != k) & (d["inner"][:, k] != 0))[0]
        torch.manual_seed(args.seed * 1000 + k)
        model = Grace(d["slots"], explanations=expl)
        epochs, best_epoch = train(model, samples(d, tr, expl), samples(d, val, expl), noise, args.seed * 1000 + k,
                                   args.max_epochs)
        with torch.no_grad():
            cond, s, e, st, _ = samples(d, test, expl, both=False)
            sp, _ = model(cond, s, e)
        p = np.clip(sp.numpy().astype(np.float64) * 4 + 1, 1, 5).ravel()
        t = (st.numpy().astype(np.float64) * 4 + 1).ravel()
        fold_rmse.append(float(np.sqrt(np.mean((p - t) ** 2))))
        truth.append(t)
        pred.append(p)
        details.append({"outer": k, "epochs": epochs, "best_epoch": best_epoch, "rmse": fold_rmse[-1]})
        print(f"fold {k + 1}/{d['folds']}: RMSE {fold_rmse[-1]:.4f} (epochs {epochs}, kept {best_epoch}) "
              f"[{time.time() - t0:.0f} s]", file=sys.stderr)
    truth, pred = np.concatenate(truth), np.concatenate(pred)
    res = {"variant": args.variant, "rmse": float(np.mean(fold_rmse)), "rmse_std": float(np.std(fold_rmse)),
           "pcc": pearson(truth, pred), "ccc": ccc(truth, pred), "folds": details,
           "torch": torch.__version__, "seconds": time.time() - t0}
    print(f"torch {args.variant}: RMSE {res['rmse']:.4f} ± {res['rmse_std']:.4f}, PCC {res['pcc']:.4f}, "
          f"CCC {res['ccc']:.4f}")
    status = 0
    if args.cpp_json:
        with open(args.cpp_json) as f:
            cpp = json.load(f)
        rows = [r for r in cpp["correctors"] if r["approach"] == args.variant]
        if not rows:
            print(f"no '{args.variant}' row in {args.cpp_json}", file=sys.stderr)
            return 2
        c = rows[0]
        d_rmse, d_pcc = abs(c["rmse"] - res["rmse"]), abs(c["pcc"] - res["pcc"])
        ok = d_rmse <= 0.02 and d_pcc <= 0.02
        print(f"C++   {args.variant}: RMSE {c['rmse']:.4f} ± {c['rmse_std']:.4f}, PCC {c['pcc']:.4f}, CCC {c['ccc']:.4f}"
              f" ({c['llm']})")
        print(f"parity: |dRMSE| = {d_rmse:.4f}, |dPCC| = {d_pcc:.4f} -> {'OK' if ok else 'FAIL'} (tolerance 0.02)")
        res["cpp"] = {"rmse": c["rmse"], "pcc": c["pcc"], "ccc": c["ccc"]}
        res["parity_ok"] = ok
        status = 0 if ok else 1
    if args.json:
        with open(args.json, "w") as f:
            json.dump(res, f, indent=2)
    return status


if __name__ == "__main__":
    sys.exit(main())
