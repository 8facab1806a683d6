#!/usr/bin/python3
"""Figures of `grace reproduce` (tools/grace/cmd_reproduce.cc).

usage: reproduce_plots.py REPORT_JSON OUT_DIR

Reads the `figures` object of report.json and writes fig_table1.png,
fig_table2.png, fig_table3.png, fig_sensitivity.png and
fig_gate_reliability.png. Twin figures are marked SYNTHETIC.
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def save(fig, out, name):
    fig.tight_layout()
    fig.savefig(f"{out}/{name}", dpi=90)
    plt.close(fig)


def table1(f, out):
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8), sharey=True)
    for ax, key, title in ((axes[0], "table1_db", "MANNERS-DB (real)"),
                           (axes[1], "table1_plus", "MANNERS-DB+ (twin, SYNTHETIC)")):
        rows = f.get(key, [])
        xs = range(len(rows))
        ours = [r["ours"] if r["ours"] is not None else 0 for r in rows]
        err = [r["ours_std"] if r["ours_std"] is not None else 0 for r in rows]
        ax.bar(xs, ours, yerr=err, color="#4c72b0", label="ours (mean ± std over outer folds)")
        ax.scatter(xs, [r["paper"] for r in rows], color="#c44e52", marker="_", s=400, zorder=3, label="paper")
        ax.set_xticks(list(xs))
        ax.set_xticklabels([r["row"] for r in rows], rotation=45, ha="right", fontsize=8)
        ax.set_ylim(0.4, 0.7)
        ax.axhline(0.5, color="grey", lw=0.5)
        ax.set_title(f"Table I, {title}", fontsize=9)
    axes[0].set_ylabel("balanced accuracy")
    axes[0].legend(fontsize=7, loc="upper left")
    save(fig, out, "fig_table1.png")


def table2(f, out):
    cells = f.get("table2", [])
    subsets = ["whole", "uncertain", "certain"]
    llms = list(dict.fromkeys(c["llm"] for c in cells))
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6))
    for ax, metric in zip(axes, ("rmse", "pcc", "ccc")):
        for i, s in enumerate(subsets):
            sub = [c for c in cells if c["subset"] == s]
            xs = [llms.index(c["llm"]) + (i - 1) * 0.27 for c in sub]
            ax.bar(xs, [c["ours_" + metric] for c in sub], width=0.25, label=f"ours {s}")
            ax.scatter(xs, [c["paper_" + metric] for c in sub], color="black", marker="_", s=120, zorder=3,
                       label="paper" if i == 0 else None)
        ax.set_xticks(range(len(llms)))
        ax.set_xticklabels(llms, rotation=30, ha="right", fontsize=7)
        ax.set_title(f"Table II {metric.upper()} (twin, SYNTHETIC)", fontsize=9)
    axes[0].set_ylim(1.0, 1.9)
    axes[0].legend(fontsize=6)
    save(fig, out, "fig_table2.png")


def table3(f, out):
    cells = f.get("table3", [])
    llms = list(dict.fromkeys(c["llm"] for c in cells))
    approaches = list(dict.fromkeys(c["approach"] for c in cells))
    fig, ax = plt.subplots(figsize=(10, 3.8))
    w = 0.8 / max(1, len(approaches))
    for i, a in enumerate(approaches):
        sub = [c for c in cells if c["approach"] == a]
        xs = [llms.index(c["llm"]) + (i - len(approaches) / 2 + 0.5) * w for c in sub]
        ax.bar(xs, [c["ours_rmse"] for c in sub], width=w * 0.9, label=f"ours {a}")
        ax.scatter(xs, [c["paper_rmse"] for c in sub], color="black", marker="_", s=100, zorder=3,
                   label="paper" if i == 0 else None)
    ax.set_xticks(range(len(llms)))
    ax.set_xticklabels(llms, fontsize=8)
    ax.set_ylim(1.0, 1.4)
    ax.set_ylabel("RMSE")
    ax.set_title("Table III per LLM (twin, SYNTHETIC)", fontsize=9)
    ax.legend(fontsize=7, ncol=3)
    save(fig, out, "fig_table3.png")


def sensitivity(f, out):
    s = f.get("sensitivity", {})
    pts = s.get("points", [])
    fig, ax = plt.subplots(figsize=(6, 3.8))
    ax.plot([p["share"] for p in pts], [p["gain"] for p in pts], "o-", label="GRACE gain over AE (twin, SYNTHETIC)")
    ax.axhspan(s.get("paper_gain_low", 0.12), s.get("paper_gain_high", 0.19), color="#c44e52", alpha=0.2,
               label="paper's gain (0.12-0.19)")
    ax.axvline(s.get("default_share", 0), color="grey", ls="--", label="twin default")
    x = s.get("share_for_paper_gain", -1)
    if x is not None and x >= 0:
        ax.axvline(x, color="#c44e52", ls=":", label=f"paper's gain reached at {x:.2f}")
    ax.set_xlabel("share of departure variance the explanations account for")
    ax.set_ylabel("AE RMSE - GRACE RMSE")
    ax.legend(fontsize=7)
    save(fig, out, "fig_sensitivity.png")


def reliability(f, out):
    pts = f.get("gate_reliability", [])
    fig, ax = plt.subplots(figsize=(4.5, 4))
    ax.plot([0, 1], [0, 1], color="grey", lw=0.8)
    ax.plot([p["mean_p"] for p in pts], [p["observed"] for p in pts], "o-")
    ax.set_xlabel("predicted P(uncertain)")
    ax.set_ylabel("observed uncertain share")
    ax.set_title("Gate reliability (LR, twin, SYNTHETIC)", fontsize=9)
    save(fig, out, "fig_gate_reliability.png")


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    with open(sys.argv[1]) as fh:
        figures = json.load(fh)["figures"]
    out = sys.argv[2]
    for draw in (table1, table2, table3, sensitivity, reliability):
        draw(figures, out)


if __name__ == "__main__":
    main()
