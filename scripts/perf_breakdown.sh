#!/usr/bin/env bash
# Where the multi-process lockstep's time goes, per process and per kind of work: samples the
# run's processes (perf record, following the supervisor's children) while `ballbot run
# --rerun off --no-mcap` runs scenario 1, and prints each process's CPU time per step split
# into the component's own computation, iceoryx2 (send, receive), the bus crate (doorbells,
# trust, step buffers, polling), the kernel (futex waits and wake-ups, the scheduler), and the
# rest, with each process's top functions.
#
#   scripts/perf_breakdown.sh [SCENARIO] [TOP]
#
# Needs perf and root (or kernel.perf_event_paranoid <= 1), and a release build
# (`cargo build --release`).
set -euo pipefail
cd "$(dirname "$0")/.."
scenario=${1:-scenarios/rest_to_rest.toml}
top=${2:-8}
freq=${PERF_FREQ:-2999}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
# The run, and beside it a watcher that notes each child's pid and role from its command line.
perf record -q -F "$freq" -o "$work/perf.data" -- bash -c '
    target/release/ballbot run "$1" --rerun off --no-mcap --out "$2/out" >/dev/null 2>&1 &
    sup=$!
    echo "$sup supervisor" >"$2/roles"
    while kill -0 "$sup" 2>/dev/null; do
        pgrep -a -P "$sup" | awk "{print \$1, \$4}" >>"$2/roles"
        sleep 0.005
    done' _ "$scenario" "$work"
perf script -i "$work/perf.data" -F pid,tid,ip,sym,dso 2>/dev/null >"$work/samples"
python3 - "$work" "$freq" "$top" <<'PY'
import collections, json, sys
work, freq, top = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
roles = {}
for line in open(f"{work}/roles"):
    fields = line.split()
    if len(fields) != 2:
        continue
    pid, role = fields
    roles.setdefault(int(pid), role)
summary = json.load(open(f"{work}/out/summary.json"))
steps = summary["steps"]
def kind(sym, dso):
    if "kernel" in dso:
        return "kernel"
    if "iceoryx2" in sym:
        return "iceoryx2"
    if sym.startswith(("bus::", "<bus::", "supervisor::actuation", "<supervisor::actuation", "samples::", "<samples::")) or "step_buffer" in sym:
        return "bus"
    if any(c in sym for c in ("model::", "plant::", "estimator::", "controller::", "clarabel", "planner::", "sim::stages", "nalgebra", "protocol::safety")):
        return "computation"
    return "other"
per = collections.defaultdict(collections.Counter)
funcs = collections.defaultdict(collections.Counter)
for line in open(f"{work}/samples"):
    parts = line.split(None, 2)
    if len(parts) < 3:
        continue
    pid = int(parts[0].split("/")[0])
    rest = parts[2].rsplit("(", 1)
    sym, dso = rest[0].strip(), rest[-1].rstrip(")\n")
    role = roles.get(pid)
    if role is None:
        continue
    per[role][kind(sym, dso)] += 1
    funcs[role][f"{kind(sym, dso):11} {sym[:90]}"] += 1
us = lambda n: n / freq * 1e6 / steps
kinds = ["computation", "iceoryx2", "bus", "kernel", "other"]
wall = summary["wall_time_s"] / steps * 1e6
print(f"CPU time per step ({steps} steps, us/step; the lockstep took {wall:.1f} us/step under perf),")
print("by process and kind of work:")
print(f"  {'process':12}" + "".join(f"{k:>12}" for k in kinds) + f"{'total':>10}")
order = ["supervisor", "plant", "estimator", "controller", "planner"]
for role in order + sorted(set(per) - set(order)):
    if role in per:
        c = per[role]
        print(f"  {role:12}" + "".join(f"{us(c[k]):12.2f}" for k in kinds) + f"{us(sum(c.values())):10.2f}")
total = sum((per[r] for r in per), collections.Counter())
print(f"  {'all':12}" + "".join(f"{us(total[k]):12.2f}" for k in kinds) + f"{us(sum(total.values())):10.2f}")
for role in order:
    if role in funcs:
        print(f"\n{role}: top functions (us/step)")
        for f, n in funcs[role].most_common(top):
            print(f"  {us(n):6.2f}  {f}")
PY
