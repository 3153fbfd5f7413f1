#!/usr/bin/env bash
# Where the multi-process lockstep's instructions go, per process and per kind of work, counted
# by valgrind's callgrind (no hardware counters needed, the same on a loaded machine): runs
# `ballbot run --rerun off --no-mcap` of the scenario for DURATION simulated seconds with every
# process under callgrind (`--trace-children=yes`), and prints per process the instructions per
# step of its lockstep loop split into: the component's computation (its stage), receiving
# (`bus::ports::Subscriber::receive_from`: iceoryx2 and the trust check), publishing
# (`bus::ports::Publisher::publish`: iceoryx2 and the doorbell), the liveness checks (a node's
# `SupervisorWatch`, the supervisor's `Procs::exited`), waiting (`bus::waiter::Waiter::wait`:
# under callgrind the processes run some 50 times slower, so the yields and wake-ups of a wait
# are counted many times over: compare this column within a run only) and the rest.
#
#   scripts/callgrind_breakdown.sh [SCENARIO] [DURATION]
#
# Needs valgrind and a release build (`cargo build --release`). The scenario's step deadline is
# raised to 100 s in a copy, so that no step misses it under callgrind.
set -euo pipefail
cd "$(dirname "$0")/.."
scenario=${1:-scenarios/rest_to_rest.toml}
duration=${2:-2}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
sed 's/^step_deadline_ms *=.*/step_deadline_ms = 100000.0/' "$scenario" >"$work/scenario.toml"
valgrind --tool=callgrind --trace-children=yes --callgrind-out-file="$work/cg.%p" \
    --toggle-collect='bus::node::run_node_with*' --toggle-collect='bus::node::run_ahead*' \
    --toggle-collect='supervisor::cosim::lockstep::Supervisor*::run' \
    target/release/ballbot run "$work/scenario.toml" --rerun off --no-mcap \
    --duration "$duration" --out "$work/out" >"$work/run.log" 2>&1
python3 - "$work" <<'PY'
import glob, json, re, subprocess, sys
work = sys.argv[1]
summary = json.load(open(f"{work}/out/summary.json"))
steps = summary["steps"]
kinds = [
    ("computation", r"^sim::stages::\w+::(on_tick|on_measurement|on_inputs|at_step)$|^supervisor::cosim::lockstep::Supervisor<S>::decide$"),
    ("receive", r"^bus::ports::Subscriber<T>::receive_from$"),
    ("publish", r"^bus::ports::Publisher<T>::publish$"),
    ("liveness", r"^bus::node::SupervisorWatch::supervisor_gone$|^supervisor::cosim::procs::Procs::exited$"),
    ("waiting", r"^bus::waiter::Waiter::wait$"),
]
loops = r"^(bus::node::run_node_with|bus::node::run_ahead|supervisor::cosim::lockstep::Supervisor<S>::run)$"
print(f"instructions per step ({steps} steps, {summary['deadline_misses']} deadline misses):")
print(f"{'process':<12}" + "".join(f"{k:>13}" for k, _ in kinds) + f"{'rest':>13}{'total':>13}")
rows = []
for path in sorted(glob.glob(f"{work}/cg.*")):
    cmd = next(l for l in open(path) if l.startswith("cmd:")).split()
    role = cmd[cmd.index("node") + 1] if "node" in cmd else "supervisor"
    out = subprocess.run(["callgrind_annotate", "--inclusive=yes", "--threshold=100", path],
                         capture_output=True, text=True).stdout
    cost = {}
    for line in out.splitlines():
        m = re.match(r"^\s*([\d,]+) \([^)]*\)\s+\S*?:(.+?) \[", line)
        if m:
            name = m.group(2)
            cost[name] = max(cost.get(name, 0), int(m.group(1).replace(",", "")))
    total = sum(c for n, c in cost.items() if re.match(loops, n))
    parts = [sum(c for n, c in cost.items() if re.search(p, n)) for _, p in kinds]
    rest = total - sum(parts)
    print(f"{role:<12}" + "".join(f"{p / steps:>13,.0f}" for p in parts)
          + f"{rest / steps:>13,.0f}{total / steps:>13,.0f}")
PY
