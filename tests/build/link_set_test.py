#!/usr/bin/python3
"""What each service binary links, read from build.ninja.

ldd cannot tell: the link uses --as-needed, so a library a binary was linked
with but does not call disappears from ldd while its code may still be
pulled in from a static archive. The link line is what a service depends on.

Serving links no research code (docs: README Layout; each CMakeLists.txt):
  grace-gate          the gate families (libsvm, liblinear, xgboost) but no
                      dataset, research, network or LLM library
  grace-autoencoder   the network library only: no libsvm, liblinear,
                      xgboost, gate, dataset or research library
  grace-llm           of common/data only the simulated LLM, the LLM result
                      files and the CSV reader; no model or research library
  grace-orchestrator  none of the above

Exit 1 naming the binary and the forbidden libraries; exit 0 with each
binary's grace_* libraries listed.

  /usr/bin/python3 tests/build/link_set_test.py --build-dir build
"""
import argparse
import os
import re
import sys

# Library name -> how it appears on a link line.
PATTERNS = {
    "libsvm": re.compile(r"(^|/)libsvm\.so|^-lsvm$"),
    "liblinear": re.compile(r"(^|/)liblinear\.so|^-llinear$"),
    "xgboost": re.compile(r"(^|/)libxgboost\.so|^-lxgboost$"),
}
for lib in ["grace_data", "grace_eval", "grace_ml_gate", "grace_ml_nn", "grace_llm", "grace_clients",
            "grace_data_sim_llm", "grace_data_llm_results", "grace_data_csv"]:
    PATTERNS[lib] = re.compile(r"(^|/)lib" + lib + r"\.a$")

RESEARCH = ["grace_data", "grace_eval", "grace_clients"]
GATE_MODELS = ["libsvm", "liblinear", "xgboost", "grace_ml_gate"]
DATA_PARTS = ["grace_data_sim_llm", "grace_data_llm_results", "grace_data_csv"]

FORBIDDEN = {
    "services/gate/grace-gate": RESEARCH + DATA_PARTS + ["grace_ml_nn", "grace_llm"],
    "services/autoencoder/grace-autoencoder": RESEARCH + DATA_PARTS + GATE_MODELS + ["grace_llm"],
    "services/llm/grace-llm": RESEARCH + GATE_MODELS + ["grace_ml_nn"],
    "services/orchestrator/grace-orchestrator": RESEARCH + DATA_PARTS + GATE_MODELS + ["grace_ml_nn", "grace_llm"],
}


def link_lines(ninja_text):
    """Output path -> its link inputs (explicit, implicit and LINK_LIBRARIES)."""
    out = {}
    current = None
    for line in ninja_text.splitlines():
        m = re.match(r"^build ([^:]+): CXX_EXECUTABLE_LINKER\S* (.*)$", line)
        if m:
            current = m.group(1).strip()
            out[current] = [t for t in m.group(2).split() if t not in ("|", "||")]
            continue
        if current and line.startswith("  "):
            m = re.match(r"^\s+LINK_LIBRARIES = (.*)$", line)
            if m:
                out[current] += m.group(1).split()
            continue
        current = None
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build-dir", required=True)
    args = ap.parse_args()
    path = os.path.join(args.build_dir, "build.ninja")
    if not os.path.exists(path):
        print(f"FAIL: {path} not found; the link-set check reads the Ninja build (scripts/setup.sh uses -G Ninja)")
        return 1
    with open(path) as f:
        lines = link_lines(f.read())
    failed = False
    for binary, forbidden in FORBIDDEN.items():
        if binary not in lines:
            print(f"FAIL: {binary}: no link statement in {path}")
            failed = True
            continue
        items = lines[binary]
        linked = sorted({lib for lib, p in PATTERNS.items() if any(p.search(t) for t in items)})
        bad = [lib for lib in forbidden if lib in linked]
        if bad:
            print(f"FAIL: {binary} links {', '.join(bad)} (links: {', '.join(linked)})")
            failed = True
        else:
            print(f"ok   {binary}: {', '.join(linked) or 'no model or data library'}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
