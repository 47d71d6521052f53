#!/usr/bin/env bash
# Generation time and peak memory of `mechgen generate` against the size of a declaration, for the
# ring of N masses and springs and the N-link pendulum (benches/generation.rs writes the declarations).
# Prints a markdown table: the best wall time of REPS runs (default 5) and the peak resident memory of
# that run, from /usr/bin/time. Run by hand:
#
#     bash benches/generation.sh [REPS]
set -euo pipefail

reps="${1:-5}"
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="$root/target/generation"
cd "$root"
cargo build --release -q --bin mechgen
MECHGEN_WRITE_DECLARATIONS="$out" cargo bench -q --bench generation
bin="$root/target/release/mechgen"

measure() {
    local file="$1" best="" rss=""
    for _ in $(seq "$reps"); do
        local line
        line="$( { /usr/bin/time -f '%e %M' "$bin" generate "$file" -o /dev/null; } 2>&1 | tail -n 1)"
        local t="${line% *}" m="${line#* }"
        if [ -z "$best" ] || awk -v a="$t" -v b="$best" 'BEGIN { exit !(a < b) }'; then
            best="$t"
            rss="$m"
        fi
    done
    printf '%s %s\n' "$best" "$rss"
}

echo "| family | N | time (s) | peak memory (MB) |"
echo "|---|---|---|---|"
for n in 1 2 3 4 5 6 7 8 9 10; do
    read -r t m < <(measure "$out/pendulum$n.mech")
    printf '| pendulum | %s | %s | %s |\n' "$n" "$t" "$(awk -v m="$m" 'BEGIN { printf "%.0f", m / 1024 }')"
done
for n in 10 25 50 100 200 400; do
    read -r t m < <(measure "$out/ring$n.mech")
    printf '| ring | %s | %s | %s |\n' "$n" "$t" "$(awk -v m="$m" 'BEGIN { printf "%.0f", m / 1024 }')"
done
