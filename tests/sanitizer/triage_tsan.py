#!/usr/bin/env python3
"""Sorts the TSan suite's report files: exit 1 when any report is not the one
known third-party pattern below, printing each report and its verdict.

The pattern (tests/sanitizer/tsan.supp suppresses the same race by name when
TSan can restore both stacks): gRPC's completion tag dispatch reading the
tag's std::function (CallbackWithSuccessTag::Run or CallbackWithStatusTag::Run
< CatchingCallback < std::function, no other frame above it, so no project
code has run yet) against gRPC's write of that tag on another thread (the
tag's Set, inside Finish / StartRead / StartWrite), in memory gRPC allocated
(gpr_malloc: the call's arena). When the writing thread has done much work
since, TSan cannot restore the earlier stack ("[failed to restore the
stack]"), so `race:grpc::internal::CallbackWithSuccessTag::Set` cannot match
and the report appears now and then (AeServiceTest.HotReload... once in
several CI runs). Only that exact shape is let through; a race with any
project frame on top, a restored earlier stack, or memory that gRPC did not
allocate still fails the suite.

usage: triage_tsan.py REPORT_FILE...
"""
import re
import sys

SEPARATOR = "=================="
TAG_RUN = re.compile(r"grpc::internal::Callback(WithSuccess|WithStatus)Tag::Run\b")
ABOVE_RUN = re.compile(r"(std::_Function_base::|std::function<|grpc::internal::CatchingCallback<)")
FRAME = re.compile(r"^\s*#(\d+) (.*)$")


def sections(report):
    """The report's paragraphs: the first access, the earlier one, the location..."""
    parts, current = [], []
    for line in report.splitlines():
        if not line.strip():
            if current:
                parts.append(current)
            current = []
        else:
            current.append(line)
    if current:
        parts.append(current)
    return parts


def frames(paragraph):
    return [m.group(2) for m in (FRAME.match(l) for l in paragraph) if m]


def is_known_tag_dispatch(report):
    if "WARNING: ThreadSanitizer: data race" not in report:
        return False
    paras = sections(report)
    first = next((p for p in paras if re.search(r"^\s*(Read|Write|Atomic \w+) of size", p[0]) or
                  re.search(r"ThreadSanitizer: data race", p[0])), None)
    previous = next((p for p in paras if re.match(r"^\s*Previous (write|read|atomic)", p[0])), None)
    location = next((p for p in paras if re.match(r"^\s*Location is heap block", p[0])), None)
    if first is None or previous is None or location is None:
        return False
    stack = frames(first)
    run_at = next((i for i, f in enumerate(stack) if TAG_RUN.search(f)), None)
    if run_at is None or run_at == 0:
        return False
    if not all(ABOVE_RUN.search(f) for f in stack[:run_at]):
        return False
    if not any("[failed to restore the stack]" in l for l in previous):
        return False
    alloc = frames(location)
    return len(alloc) >= 2 and alloc[1].startswith("gpr_malloc")


def main(paths):
    unexplained = 0
    for path in paths:
        text = open(path, errors="replace").read()
        reports = [r for r in text.split(SEPARATOR) if "ThreadSanitizer" in r]
        if not reports:
            print(f"== {path}: no report in it (unexplained)")
            print(text[:4000])
            unexplained += 1
            continue
        for report in reports:
            if is_known_tag_dispatch(report):
                print(f"== {path}: gRPC's tag dispatch against gRPC's own write, earlier stack not "
                      f"restorable (known, see tests/sanitizer/triage_tsan.py)")
            else:
                print(f"== {path}: UNEXPLAINED report")
                print(report.strip()[:6000])
                unexplained += 1
    return 1 if unexplained else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
