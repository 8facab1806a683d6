#!/bin/sh
# check_canary.sh BINARY REPORT FUNCTION [ARG...]: passes when BINARY (run
# with the ARGs) exits non-zero and its output holds the sanitizer's REPORT
# line and a stack frame naming FUNCTION (the planted defect, not something
# else going wrong).
bin=$1 report=$2 fn=$3
shift 3
out=$("$bin" "$@" 2>&1)
rc=$?
printf '%s\n' "$out" | head -40
if [ "$rc" -eq 0 ]; then
  echo "CANARY NOT CAUGHT: $bin exited 0; the sanitizer did not stop the planted defect"
  exit 1
fi
printf '%s\n' "$out" | grep -q "$report" || { echo "CANARY: exit $rc but no '$report' in the output"; exit 1; }
printf '%s\n' "$out" | grep -q "$fn" || { echo "CANARY: the report does not name $fn"; exit 1; }
echo "canary caught: exit $rc, '$report' in $fn"
