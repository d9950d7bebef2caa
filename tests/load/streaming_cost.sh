#!/usr/bin/env bash
# The server's cost of streaming, measured on its own threads: CPU seconds of the network thread
# (the main thread, tid == pid) against the render threads, over 4 s of steady streaming while
# frameless-load runs N orbiting clients on loopback. A measurement, not a test (make test does
# not run it): the machine is shared and noisy.
#   tests/load/streaming_cost.sh CLIENTS ENCODING shared|separate
set -euo pipefail
cd "$(dirname "$0")/../.."
clients=${1:-1} encoding=${2:-zstd} mode=${3:-shared}
port=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
build/bin/frameless serve --port "$port" --threads 2 > /dev/null 2>&1 &
server=$!
trap 'kill -INT $server 2>/dev/null || true' EXIT
sleep 1
snapshot() { for t in /proc/$server/task/*; do read -r -a f < "$t/stat"; echo "${t##*/} $((f[13] + f[14]))"; done; }
out=$(mktemp -d)
.venv/bin/frameless-load "ws://127.0.0.1:$port/ws" --clients "$clients" --duration 7 --encoding "$encoding" \
  --session-mode "$mode" --motion orbit --json "$out/load.json" > /dev/null &
load=$!
sleep 2  # past the sessions' setup (allocating their Views), into steady streaming
snapshot > "$out/before"
sleep 4
snapshot > "$out/after"
wait $load
python3 - "$server" "$out" <<'PY'
import json, sys
pid, out = sys.argv[1], sys.argv[2]
before = dict(l.split() for l in open(f"{out}/before"))
after = dict(l.split() for l in open(f"{out}/after"))
ticks = {t: int(after[t]) - int(before.get(t, 0)) for t in after}
network = ticks.get(pid, 0)
render = sum(sorted((v for t, v in ticks.items() if t != pid), reverse=True)[:2])
total = json.load(open(f"{out}/load.json"))["total"]
print(json.dumps({"network_thread_cpu_s": network / 100, "render_threads_cpu_s": render / 100,
                  "network_share_of_render": network / max(1, render), "deltas_per_s": total["deltas_per_s"],
                  "pixels_per_s": total["pixels_per_s"], "bytes_per_s": total["bytes_per_s"],
                  "latency_ms": total["latency_ms"]}))
PY
