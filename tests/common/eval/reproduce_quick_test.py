#!/usr/bin/python3
"""ctest eval_reproduce_quick: `grace reproduce --quick` writes every figure
file, and every number of the paper's Tables I-III and Fig. 3 appears in
report.md. The numbers are read from the paper's LaTeX source
(../shared/paper), not from the project's copy of them, so a number the
report drops or misprints fails the test. Then `--render-only` on the same
directory writes the same report.md and report.html from report.json, also
from a report.json without the twin statistics (the format written before
they were recorded), and the derived sections are there.

usage: reproduce_quick_test.py --grace BIN --paper TEX --mannersdb DIR --work DIR
Exit 77 (skip) when the real MANNERS-DB or the paper is absent.
"""
import argparse
import json
import os
import shutil
import re
import subprocess
import sys
import time

FIGURES = ["fig_table1.png", "fig_table2.png", "fig_table3.png", "fig_sensitivity.png", "fig_gate_reliability.png"]


def paper_numbers(tex):
    """Every 0.00-style number inside the tabular environments and Fig. 3's probabilities."""
    numbers = set()
    inside = False
    for line in tex.splitlines():
        if "\\begin{tabular}" in line:
            inside = True
        if inside or "$p$:" in line:
            body = re.sub(r"\\[a-zA-Z]+", " ", line)  # drop LaTeX commands (\textbf, \hspace{1.25em} keeps digits)
            body = re.sub(r"\{-?[0-9.]+em\}", " ", body)
            numbers.update(re.findall(r"(?<![0-9.])[0-9]\.[0-9]{2}(?![0-9])", body))
        if "\\end{tabular}" in line:
            inside = False
    return numbers


def read(path):
    return open(path).read() if os.path.exists(path) else ""


def check_render_only(grace, mannersdb, out, report):
    """--render-only gives the same report, with and without the twin statistics in report.json."""
    failures = []
    for title in ("### CCC and the spread of the predictions", "### Fig. 3, vector C"):
        if title not in report:
            failures.append(f"report.md has no section '{title}'")
    if "Not computed" in report:
        failures.append("report.md has a derived section that was not computed")
    html = read(os.path.join(out, "report.html"))
    old = out + "_old_json"
    shutil.rmtree(old, ignore_errors=True)
    shutil.copytree(out, old)
    j = json.load(open(os.path.join(old, "report.json")))
    for key in ("twin", "twin_statistics"):
        if key not in j:
            failures.append(f"report.json has no '{key}'")
        j.pop(key, None)
    json.dump(j, open(os.path.join(old, "report.json"), "w"))
    for d in (out, old):
        for f in ("report.md", "report.html"):
            os.remove(os.path.join(d, f))
        r = subprocess.run([grace, "reproduce", "--render-only", d, "--mannersdb", mannersdb],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        if r.returncode != 0:
            failures.append(f"--render-only {d} failed with {r.returncode}: {r.stderr[-1000:]}")
            continue
        if read(os.path.join(d, "report.md")) != report:
            failures.append(f"--render-only {d}: report.md differs from the run's")
        if read(os.path.join(d, "report.html")) != html:
            failures.append(f"--render-only {d}: report.html differs from the run's")
        for f in FIGURES:
            if not os.path.exists(os.path.join(d, f)):
                failures.append(f"--render-only {d}: missing {f}")
    empty = out + "_empty"
    os.makedirs(empty, exist_ok=True)
    r = subprocess.run([grace, "reproduce", "--render-only", empty], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                       text=True)
    if r.returncode == 0 or "report.json" not in r.stderr:
        failures.append(f"--render-only on a directory without report.json: exit {r.returncode}, {r.stderr!r}")
    r = subprocess.run([grace, "reproduce", "--render-only", out, "--out", out], stdout=subprocess.PIPE,
                       stderr=subprocess.PIPE, text=True)
    if r.returncode != 2:
        failures.append(f"--render-only with --out: exit {r.returncode}, want 2 (invalid argument)")
    return failures


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--grace", required=True)
    ap.add_argument("--paper", required=True)
    ap.add_argument("--mannersdb", required=True)
    ap.add_argument("--work", required=True)
    a = ap.parse_args()
    if not os.path.exists(os.path.join(a.mannersdb, "not_normallized.csv")) or not os.path.exists(a.paper):
        print("SKIPPED: real MANNERS-DB or the paper not found")
        return 77
    out = os.path.join(a.work, "reproduce_quick")
    start = time.time()
    r = subprocess.run([a.grace, "reproduce", "--quick", "--out", out, "--mannersdb", a.mannersdb, "--threads", "2"],
                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    took = time.time() - start
    sys.stderr.write(r.stderr[-4000:])
    if r.returncode != 0:
        print(f"grace reproduce --quick failed with {r.returncode}")
        return 1
    print(f"grace reproduce --quick took {took:.0f} s")
    failures = []
    for f in FIGURES + ["report.md", "report.html", "report.json"]:
        p = os.path.join(out, f)
        if not os.path.exists(p) or os.path.getsize(p) == 0:
            failures.append(f"missing or empty: {f}")
    report = open(os.path.join(out, "report.md")).read() if os.path.exists(os.path.join(out, "report.md")) else ""
    numbers = paper_numbers(open(a.paper).read())
    if len(numbers) < 40:
        failures.append(f"read only {len(numbers)} distinct numbers from the paper's tables: parser broken?")
    for n in sorted(numbers):
        if not re.search(r"\| " + re.escape(n) + r" \|", report):
            failures.append(f"paper number {n} is not a paper cell of report.md")
    if "SYNTHETIC" not in report:
        failures.append("report.md never says SYNTHETIC")
    failures += check_render_only(a.grace, a.mannersdb, out, report)
    for f in failures:
        print("FAIL:", f)
    print(f"{len(numbers)} distinct paper numbers checked, {len(failures)} failures")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
