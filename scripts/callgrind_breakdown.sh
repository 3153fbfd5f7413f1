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
# The figures per step are the difference of a run of DURATION and one of three times as long,
# divided by the difference of their steps: the start-up work that the loop functions do before
# their first step (opening ports, reading the scenario) cancels out. The liveness checks run on
# the wall clock (`bus::node::SupervisorWatch`), so under callgrind they are counted far more
# often per step than in a normal run: compare that column within a run only, like waiting.
#
# Needs valgrind and a release build (`cargo build --release`; `BALLBOT=path` measures another
# binary, e.g. an earlier build to compare with). The scenario's step deadline is raised to
# 100 s in a copy, so that no step misses it under callgrind.
set -euo pipefail
cd "$(dirname "$0")/.."
scenario=${1:-scenarios/rest_to_rest.toml}
duration=${2:-2}
ballbot=${BALLBOT:-target/release/ballbot}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
sed 's/^step_deadline_ms *=.*/step_deadline_ms = 100000.0/' "$scenario" >"$work/scenario.toml"
long=$(python3 -c "print(3 * float('$duration'))")
for run in short long; do
    seconds=$([ "$run" = short ] && echo "$duration" || echo "$long")
    mkdir -p "$work/$run"
    valgrind --tool=callgrind --trace-children=yes --callgrind-out-file="$work/$run/cg.%p" \
        --toggle-collect='bus::node::run_node_with*' --toggle-collect='bus::node::run_ahead*' \
        --toggle-collect='supervisor::cosim::lockstep::Supervisor*::run' \
        "$ballbot" run "$work/scenario.toml" --rerun off --no-mcap \
        --duration "$seconds" --out "$work/$run/out" >"$work/$run/run.log" 2>&1 || {
        echo "the run of $seconds s under callgrind failed:" >&2
        tail -n 5 "$work/$run/run.log" >&2
        exit 1
    }
done
python3 - "$work" <<'PY'
import glob, json, re, subprocess, sys
work = sys.argv[1]
kinds = [
    ("computation", r"^sim::stages::\w+::(on_tick|on_measurement|on_inputs|at_step)$|^supervisor::cosim::lockstep::Supervisor<S>::decide$"),
    ("receive", r"^bus::ports::Subscriber<T>::receive_from$"),
    ("publish", r"^bus::ports::Publisher<T>::publish$"),
    ("liveness", r"^bus::node::SupervisorWatch::supervisor_gone$|^supervisor::cosim::procs::Procs::exited$"),
    ("waiting", r"^bus::waiter::Waiter::wait$"),
]
loops = r"^(bus::node::run_node_with|bus::node::run_ahead|supervisor::cosim::lockstep::Supervisor<S>::run)$"


def costs(run):
    """Per process (by role): the loop's total and each kind's instructions."""
    out = {}
    for path in sorted(glob.glob(f"{work}/{run}/cg.*")):
        cmd = next(l for l in open(path) if l.startswith("cmd:")).split()
        role = cmd[cmd.index("node") + 1] if "node" in cmd else "supervisor"
        text = subprocess.run(["callgrind_annotate", "--inclusive=yes", "--threshold=100", path],
                              capture_output=True, text=True).stdout
        cost = {}
        for line in text.splitlines():
            m = re.match(r"^\s*([\d,]+) \([^)]*\)\s+\S*?:(.+?) \[", line)
            if m:
                name = m.group(2)
                cost[name] = max(cost.get(name, 0), int(m.group(1).replace(",", "")))
        total = sum(c for n, c in cost.items() if re.match(loops, n))
        parts = [sum(c for n, c in cost.items() if re.search(p, n)) for _, p in kinds]
        out[role] = [*parts, total]
    return out


def steps(run):
    summary = json.load(open(f"{work}/{run}/out/summary.json"))
    return summary["steps"], summary["deadline_misses"]


(short_steps, short_misses), (long_steps, long_misses) = steps("short"), steps("long")
short, long = costs("short"), costs("long")
n = long_steps - short_steps
print(f"instructions per step (runs of {short_steps} and {long_steps} steps, their difference;"
      f" {short_misses} and {long_misses} deadline misses):")
print(f"{'process':<12}" + "".join(f"{k:>13}" for k, _ in kinds) + f"{'rest':>13}{'total':>13}")
for role in long:
    d = [b - a for a, b in zip(short.get(role, [0] * (len(kinds) + 1)), long[role])]
    *parts, total = d
    rest = total - sum(parts)
    print(f"{role:<12}" + "".join(f"{p / n:>13,.0f}" for p in parts)
          + f"{rest / n:>13,.0f}{total / n:>13,.0f}")
PY
