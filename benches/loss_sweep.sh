#!/usr/bin/env bash
# Uploads mission files to `antplan sim --drop P --seed S` over loopback UDP for a range of
# seeds and prints one line per run and a success count per mission. Bounded: every sim stops
# after --duration, every upload after `timeout`. Usage:
#   benches/loss_sweep.sh P SEEDS MISSION...   (e.g. benches/loss_sweep.sh 0.3 20 missions/*.yaml)
set -u
P=${1:?loss probability}; SEEDS=${2:?number of seeds}; shift 2
BIN=${ANTPLAN:-target/release/antplan}
TMP=$(mktemp -d)
run_one() { # mission seed
  local m=$1 s=$2 out="$TMP/$(basename "$1").$2"
  "$BIN" sim --listen udpin:127.0.0.1:0 --drop "$P" --seed "$s" --duration 400 >"$out.sim" 2>&1 &
  local sim=$!
  for _ in $(seq 50); do grep -q 'use --to' "$out.sim" 2>/dev/null && break; sleep 0.1; done
  local ep; ep=$(grep -o 'use --to [^ ]*' "$out.sim" | awk '{print $3}')
  local t0; t0=$(date +%s.%N)
  timeout 360 "$BIN" upload "$m" --to "$ep" >"$out.up" 2>&1
  local rc=$?
  local t1; t1=$(date +%s.%N)
  kill "$sim" 2>/dev/null; wait "$sim" 2>/dev/null
  local attempts; attempts=$(grep -c 'starting it again' "$out.up")
  printf '%s seed %2d rc %d attempts %d %.1f s\n' "$(basename "$m")" "$s" "$rc" "$((attempts + 1))" "$(echo "$t1 - $t0" | bc)"
}
for m in "$@"; do
  ( for s in $(seq 1 "$SEEDS"); do run_one "$m" "$s"; done ) >"$TMP/$(basename "$m").log" &
done
wait
for m in "$@"; do
  log="$TMP/$(basename "$m").log"
  cat "$log"
  ok=$(grep -c ' rc 0 ' "$log"); n=$(wc -l <"$log")
  mean=$(awk '{t+=$(NF-1)} END {if (NR) printf "%.1f", t/NR}' "$log")
  echo "== $(basename "$m"): $ok of $n verified at drop $P (mean $mean s)"
done
rm -rf "$TMP"
