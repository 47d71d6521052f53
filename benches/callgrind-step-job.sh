#!/usr/bin/env bash
# Instructions of the step job (issue 15) with 64 samples on one thread, counted by callgrind:
#   bash benches/callgrind-step-job.sh BINARY MODEL [montecarlo options, e.g. --simd avx2 --lanes 8]
# prints the total; the profile is left in $OUT (default target/callgrind-step-job.out) for
# `callgrind_annotate`. Instruction counts repeat exactly on a noisy machine; wall time does not.
set -euo pipefail
bin=${1:?usage: callgrind-step-job.sh BINARY MODEL [options]}
model=${2:?usage: callgrind-step-job.sh BINARY MODEL [options]}
shift 2
out=${OUT:-target/callgrind-step-job.out}
summary=$(mktemp --suffix=.json)
trap 'rm -f "$summary"' EXIT
rm -f "$summary"
valgrind --tool=callgrind --callgrind-out-file="$out" "$bin" montecarlo --model "$model" --samples 64 --seed 1 \
  --vary 'ks=uniform(34563.6,42244.4)' 'ms=uniform(395.46,483.34)' 'bs=uniform(3234,3952)' \
         'mu=uniform(38.07,46.53)' 'kt=uniform(279000,341000)' 'ktl=uniform(171000,209000)' \
         'bt=uniform(2790,3410)' \
  --road 'step:t0=1,t1=1.01,h=0.05+step:t0=6,t1=6.01,h=-0.05' --t-end 10 \
  --metrics suspension_travel_max -o "$summary" --threads 1 "$@" 2>&1 | grep "Collected" | awk '{print $4}'
