#!/usr/bin/env bash
# Peer comparison of the McPherson right-hand sides: CasADi-generated C and sympy.lambdify against
# mechgen (see benches/peers/README.md). Run by hand, never in CI:
#
#     bash benches/peers/run.sh [--budget S] [--sympy-reps N] [--bench-timeout S]
#
# Sets up a venv under target/peers/venv (PYTHON overrides the interpreter, default python3), builds
# mechgen in release mode, and writes target/peers/results.md. Exits non-zero when a value check fails.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
out="$root/target/peers"
venv="$out/venv"

mkdir -p "$out"
if [ ! -x "$venv/bin/python" ]; then
    "${PYTHON:-python3}" -m venv "$venv"
fi
"$venv/bin/python" -m pip install -q --disable-pip-version-check -r "$here/requirements.txt"

(cd "$root" && cargo build --release -q)

exec "$venv/bin/python" "$here/peers.py" --root "$root" --out "$out" "$@"
