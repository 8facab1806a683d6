#!/usr/bin/python3
"""Plots of `grace eval interactive --json FILE` (SYNTHETIC: the twin).

  /usr/bin/python3 scripts/plot_interactive.py FILE OUT_DIR

Writes OUT_DIR/interactive_questions.png (RMSE after k questions: value of
information vs random vs fixed order, the best value-of-information variant
and the two oracles when the JSON has them), interactive_memory.png (RMSE over the
number of a person's past explanations: with memory, without, full
explanation) and interactive_ask_budget.png (RMSE against the share of
scenes that ask, the paper's threshold marked). Needs python3-matplotlib.
"""
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    with open(sys.argv[1]) as f:
        r = json.load(f)
    out = sys.argv[2]
    os.makedirs(out, exist_ok=True)
    tag = "SYNTHETIC (twin), " + r.get("llm", "")
    written = []

    q = r["questions"]
    fig, ax = plt.subplots(figsize=(5, 3.4), dpi=100)
    # The oracle (the best answer per annotation, a bound for any rule) and
    # the best calibrated variant, when the JSON has them (older files do not).
    lines = [("voi", "o-"), ("random", "s--"), ("fixed", "^:")]
    variants = [p for p in q.get("policies", []) if p.startswith("voi_")]
    if variants:
        best = min(variants, key=lambda p: q[p]["curve"][1]["rmse"])
        lines.append((best, "d-."))
    if "answer_oracle" in q:
        lines.append(("answer_oracle", "kx--"))
    if "oracle" in q:
        lines.append(("oracle", "k*-"))
    for name, style in lines:
        curve = q[name]["curve"]
        ax.plot([c["questions"] for c in curve], [c["rmse"] for c in curve], style, label=name)
    ax.axhline(q["llm_scores"]["rmse"], color="grey", lw=0.8, label="raw LLM")
    ax.set_xlabel("questions answered")
    ax.set_ylabel("RMSE of final scores")
    ax.set_title("Questions: " + tag, fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    written.append(os.path.join(out, "interactive_questions.png"))
    fig.savefig(written[-1])

    m = r["memory"]["curve"]
    fig, ax = plt.subplots(figsize=(5, 3.4), dpi=100)
    xs = [c["past_explanations"] for c in m]
    for key, style, label in (("with_memory", "o-", "with memory"), ("without", "s--", "without (LLM)"),
                              ("full_explanation", "^:", "full explanation")):
        ax.plot(xs, [c[key]["rmse"] for c in m], style, label=label)
    ax2 = ax.twinx()
    ax2.bar(xs, [c["hit_rate"] for c in m], alpha=0.15, color="k")
    ax2.set_ylim(0, 1)
    ax2.set_ylabel("memory hit rate (bars)", fontsize=8)
    ax.set_xlabel("past explanations of the same person")
    ax.set_ylabel("RMSE")
    ax.set_title("Memory: " + tag, fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    written.append(os.path.join(out, "interactive_memory.png"))
    fig.savefig(written[-1])

    b = r["ask_budget"]
    fig, ax = plt.subplots(figsize=(5, 3.4), dpi=100)
    rates = [100 * c["ask_rate"] for c in b["curve"]]
    ax.plot(rates, [c["rmse"] for c in b["curve"]], "o-", label="RMSE")
    ax.axvline(100 * b["paper_ask_rate"], color="r", ls="--",
               label="paper's threshold (p >= %.2f)" % b["paper_threshold"])
    ax.set_xlabel("scenes that ask (%)")
    ax.set_ylabel("RMSE of final scores")
    ax.set_title("Ask budget: " + tag, fontsize=9)
    # PCC on the right axis: the same curve seen as agreement.
    ax2 = ax.twinx()
    ax2.plot(rates, [c["pcc"] for c in b["curve"]], "s:", color="g", label="PCC")
    ax2.set_ylabel("PCC (dotted)", fontsize=8)
    lines = ax.get_legend_handles_labels()
    lines2 = ax2.get_legend_handles_labels()
    ax.legend(lines[0] + lines2[0], lines[1] + lines2[1], fontsize=8)
    fig.tight_layout()
    written.append(os.path.join(out, "interactive_ask_budget.png"))
    fig.savefig(written[-1])
    for w in written:
        print("wrote", w)


if __name__ == "__main__":
    main()
