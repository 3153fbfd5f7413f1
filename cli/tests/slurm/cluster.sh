#!/usr/bin/env bash
# A real one-node Slurm cluster on this machine, for the integration test that
# submits job arrays with sbatch.
#
#   cluster.sh up     install slurm-wlm and munge if missing, write the config,
#                     start munged, slurmctld and slurmd, wait until the node is
#                     idle. Exits 0 at once if the cluster is already up.
#   cluster.sh down   cancel the jobs left in the cluster, stop the daemons this
#                     script started and wait until they have exited.
#
# Needs root. slurmctld and slurmd run as root, munged as the munge user (as
# root it rejects the munge-owned /var/lib/munge); they daemonize themselves and
# write their PIDs to pid files under $STATE_DIR. Each `up` starts slurmctld
# without the jobs of an earlier run (job IDs go on counting).
#
# No accounting database: a finished job stays visible to `scontrol show job`
# (JobState, ExitCode) for MinJobAge = 300 s, and gets a line in $JOBCOMP_LOG
# (JobId= ... JobState= ... ArrayJobId= ArrayTaskId= ... ExitCode=).
set -euo pipefail

# How the slurm.conf this script writes starts (then the script's path); a conf
# that starts otherwise is not ours.
readonly MARKER='# Written by ballbot'
readonly CONF=/etc/slurm/slurm.conf
readonly STATE_DIR=/run/ballbot-slurm
readonly LOG_DIR=/var/log/ballbot-slurm
readonly JOBCOMP_LOG=$LOG_DIR/jobcomp.log
readonly CTLD_SPOOL=/var/lib/slurm/slurmctld
readonly SLURMD_SPOOL=/var/lib/slurm/slurmd
readonly MUNGE_KEY=/etc/munge/munge.key
readonly MUNGE_SOCKET_DIR=/run/munge
readonly MUNGE_STATE_DIR=$STATE_DIR/munge # munge-owned, for munged's pid file
readonly PARTITION=test
readonly UP_TIMEOUT=60   # seconds for the node to become idle
readonly DOWN_TIMEOUT=30 # seconds for jobs to end and daemons to exit

die() {
    echo "cluster.sh: $*" >&2
    exit 1
}

# The last lines of every daemon log, for a failure message.
print_logs() {
    local log
    for log in "$LOG_DIR"/munged.log "$LOG_DIR"/slurmctld.log "$LOG_DIR"/slurmd.log; do
        [[ -s $log ]] || continue
        echo "---- tail of $log ----" >&2
        tail -n 25 "$log" >&2
    done
}

# A failed start: the logs, then what was started is stopped again.
fail() {
    print_logs
    down >/dev/null 2>&1 || true
    die "$*"
}

# Whether process $1 runs and is named $2. A zombie (state Z) has exited: this
# machine's init reaps orphans late.
running() {
    local pid=$1 name=$2 stat comm
    stat=$(cat "/proc/$pid/stat" 2>/dev/null) || return 1
    comm=$(cat "/proc/$pid/comm" 2>/dev/null) || return 1
    [[ $comm == "$name" && ${stat##*) } != Z* ]]
}

exited() { ! running "$@"; }

pid_file() {
    if [[ $1 == munged ]]; then
        echo "$MUNGE_STATE_DIR/munged.pid"
    else
        echo "$STATE_DIR/$1.pid"
    fi
}

# The PID this script recorded for daemon $1, if that daemon still runs.
daemon_pid() {
    local pid
    pid=$(cat "$(pid_file "$1")" 2>/dev/null) || return 1
    running "$pid" "$1" && echo "$pid"
}

# Polls command "$@" every 0.2 s until it succeeds or $timeout seconds passed.
wait_for() {
    local timeout=$1
    shift
    local deadline=$((SECONDS + timeout))
    until "$@"; do
        ((SECONDS < deadline)) || return 1
        sleep 0.2
    done
}

munge_works() { munge -n </dev/null 2>/dev/null | unmunge >/dev/null 2>&1; }
ctld_answers() { scontrol ping 2>/dev/null | grep -q 'is UP'; }
node_state() { sinfo -h -n "$(hostname -s)" -o %T 2>/dev/null; }
node_idle() { [[ $(node_state) == idle ]]; }
# Jobs the cluster has not finished with.
unfinished_jobs() { squeue -h -t PENDING,RUNNING,SUSPENDED,COMPLETING -o %A 2>/dev/null; }
no_jobs_left() { [[ -z $(unfinished_jobs) ]]; }

# Up and able to run jobs: our slurmctld and slurmd run, munge works (our
# munged or one this script found running), the node takes jobs.
healthy() {
    [[ -f $CONF ]] && daemon_pid slurmctld >/dev/null && daemon_pid slurmd >/dev/null &&
        munge_works && [[ $(node_state) =~ ^(idle|mixed|allocated|completing)$ ]]
}

install_if_missing() {
    local cmd missing=()
    for cmd in sbatch squeue scontrol sinfo slurmctld slurmd munged munge unmunge; do
        command -v "$cmd" >/dev/null || missing+=("$cmd")
    done
    ((${#missing[@]} == 0)) && return
    echo "cluster.sh: installing slurm-wlm and munge (missing: ${missing[*]})"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends slurm-wlm munge >/dev/null
}

make_munge_key() {
    [[ -s $MUNGE_KEY ]] && return
    echo "cluster.sh: creating $MUNGE_KEY"
    install -d -o munge -g munge -m 0700 "$(dirname "$MUNGE_KEY")"
    (umask 077 && dd if=/dev/urandom of="$MUNGE_KEY" bs=1024 count=1 status=none)
    chown munge:munge "$MUNGE_KEY"
    chmod 0400 "$MUNGE_KEY"
}

write_conf() {
    if [[ -e $CONF && $(head -n 1 "$CONF") != "$MARKER"* ]]; then
        die "$CONF exists and was not written by this script; not overwriting it (move it away to use this test cluster)"
    fi
    local node cpus mem_mb
    node=$(hostname -s)
    cpus=$(nproc)
    # RealMemory a bit under the real memory: a node configured with more
    # memory than slurmd finds is drained as invalid.
    mem_mb=$(awk '/^MemTotal:/ { printf "%d", $2 / 1024 * 0.95 }' /proc/meminfo)
    mkdir -p "$(dirname "$CONF")"
    # Addresses are 127.0.0.1, so the host name needs no resolution; the names
    # are `hostname -s`, which slurmctld and slurmd match themselves against.
    cat >"$CONF" <<EOF
$MARKER cli/tests/slurm/cluster.sh; cluster.sh up overwrites this file.
ClusterName=ballbot
SlurmctldHost=$node(127.0.0.1)
SlurmUser=root
AuthType=auth/munge
CredType=cred/munge
MpiDefault=none
MailProg=/bin/true
# No cgroups: processes are tracked through /proc, tasks are not confined.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
# No accounting database: finished jobs are recorded here, one line each.
JobCompType=jobcomp/filetxt
JobCompLoc=$JOBCOMP_LOG
# CPUs are the consumable: one job per CPU, memory is not tracked.
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
# Schedule every 2 s (not 60 s and 30 s).
SchedulerParameters=sched_interval=2,bf_interval=2
# A job whose dependency can no longer be met (afterok on a failed job) is
# cancelled instead of pending for ever.
DependencyParameters=kill_invalid_depend
StateSaveLocation=$CTLD_SPOOL
SlurmdSpoolDir=$SLURMD_SPOOL
SlurmctldPidFile=$STATE_DIR/slurmctld.pid
SlurmdPidFile=$STATE_DIR/slurmd.pid
SlurmctldLogFile=$LOG_DIR/slurmctld.log
SlurmdLogFile=$LOG_DIR/slurmd.log
# A node that was down comes back by itself when its slurmd registers.
ReturnToService=2
# Short timeouts for a test; finished jobs stay known for 5 min.
SlurmctldTimeout=10
SlurmdTimeout=10
KillWait=5
MinJobAge=300
NodeName=$node NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=$PARTITION Nodes=$node Default=YES MaxTime=INFINITE State=UP
EOF
}

# Starts munged unless munge already works (a munged this script did not start,
# e.g. the system's service: it is used and left alone).
start_munged() {
    if munge_works; then
        echo "cluster.sh: using the munged already running"
        return
    fi
    install -d -o munge -g munge -m 0755 "$MUNGE_SOCKET_DIR" "$MUNGE_STATE_DIR"
    install -o munge -g munge -m 0640 /dev/null "$LOG_DIR/munged.log"
    runuser -u munge -- munged --pid-file="$(pid_file munged)" --log-file="$LOG_DIR/munged.log" \
        </dev/null >>"$LOG_DIR/munged.log" 2>&1 || fail "munged did not start"
    wait_for 10 munge_works || fail "munge does not work after starting munged"
}

# slurmctld and slurmd daemonize themselves and write their pid files. Their
# output goes to the log, not to our stdout: a caller reading our output
# through a pipe would otherwise wait for the daemons to end.
start_slurm() {
    slurmctld -c </dev/null >>"$LOG_DIR/slurmctld.log" 2>&1 || fail "slurmctld did not start"
    wait_for 20 ctld_answers || fail "slurmctld does not answer scontrol ping"
    slurmd </dev/null >>"$LOG_DIR/slurmd.log" 2>&1 || fail "slurmd did not start"
    if ! wait_for "$UP_TIMEOUT" node_idle; then
        echo "node state: $(node_state)" >&2
        sinfo -h -R >&2 || true
        fail "node $(hostname -s) not idle after ${UP_TIMEOUT} s"
    fi
}

up() {
    ((EUID == 0)) || die "must run as root"
    install_if_missing
    if healthy; then
        echo "slurm cluster already up: node $(hostname -s) $(node_state), partition $PARTITION"
        return
    fi
    # Whatever is left of an earlier start goes first.
    down >/dev/null
    make_munge_key
    write_conf
    mkdir -p "$STATE_DIR" "$LOG_DIR" "$CTLD_SPOOL" "$SLURMD_SPOOL"
    : >"$LOG_DIR/slurmctld.log"
    : >"$LOG_DIR/slurmd.log"
    : >"$JOBCOMP_LOG"
    start_munged
    start_slurm
    echo "slurm cluster up: node $(hostname -s) idle, $(nproc) CPUs, partition $PARTITION; conf $CONF, logs $LOG_DIR"
}

# Cancels every job the cluster still has and waits until none is left: slurmd
# leaves running job steps alone when it stops.
cancel_jobs() {
    daemon_pid slurmctld >/dev/null && daemon_pid slurmd >/dev/null || return 0
    local jobs
    jobs=$(unfinished_jobs) || return 0
    [[ -n $jobs ]] || return 0
    # shellcheck disable=SC2086 # one argument per job ID
    scancel $jobs 2>/dev/null || true
    wait_for "$DOWN_TIMEOUT" no_jobs_left ||
        echo "cluster.sh: jobs still there after ${DOWN_TIMEOUT} s: $jobs" >&2
}

# Stops daemon $1 if this script started it and waits until it has exited.
stop_daemon() {
    local name=$1 pid
    if pid=$(daemon_pid "$name"); then
        kill -TERM "$pid" 2>/dev/null || true
        if ! wait_for "$DOWN_TIMEOUT" exited "$pid" "$name"; then
            echo "cluster.sh: $name ($pid) still runs after SIGTERM and ${DOWN_TIMEOUT} s; killing it" >&2
            kill -KILL "$pid" 2>/dev/null || true
            wait_for 10 exited "$pid" "$name" || die "$name ($pid) does not exit"
        fi
        echo "cluster.sh: stopped $name ($pid)"
    fi
    rm -f "$(pid_file "$name")"
}

down() {
    ((EUID == 0)) || die "must run as root"
    cancel_jobs
    stop_daemon slurmd
    stop_daemon slurmctld
    stop_daemon munged
    echo "slurm cluster down"
}

case ${1:-} in
up) up ;;
down) down ;;
*) die "usage: cluster.sh up|down" ;;
esac
