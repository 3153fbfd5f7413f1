"""The transport cost of one lockstep step for a controller written in pure Python on the
official iceoryx2 bindings (PyPI `iceoryx2==0.10.0`): receive a tick, a reference and an
estimate as ctypes structs, copy them into NumPy arrays, publish a command. This is the
alternative to the `ballbot` package (a PyO3 extension on the Rust `protocol` crate); it
measures the samples' round trip alone, without the wake-ups (the doorbell futex page would
have to be reimplemented with ctypes), the join handshake or the trust check.

    python3 python/bench/pure_python_transport.py [STEPS]

Prints the median of 5 repetitions in microseconds per step, and writes it to
`docs/bench/pure_python_transport.json` (`us_per_step`, `steps`, `runs`; see `record.py`).
"""

import ctypes
import statistics
import sys
import time

import iceoryx2 as iox2
import numpy as np
from record import write_record

F64 = ctypes.c_double


def sample_type(name, fields):
    """A ctypes struct with the bus sample header and `fields` (name, count) of f64."""
    spec = [("step", ctypes.c_uint64), ("sim_time", F64), ("sender", ctypes.c_uint64)]
    spec += [(f, F64 * n) for f, n in fields]
    return type(name, (ctypes.Structure,), {"_fields_": spec, "type_name": staticmethod(lambda: name)})


Tick = sample_type("Tick", [("tau_v", 3), ("ids", 2)])
Estimate = sample_type("Estimate", [("q", 5), ("dq", 5), ("disturbance", 4)])
# obstacle_count (a u64, the same 8 bytes) then the 4 half-planes' normals, offsets and speeds,
# and the movers' discs (5 values a row).
Reference = sample_type(
    "Reference",
    [("q", 5), ("dq", 5), ("ddq", 5), ("tau_ff", 3), ("obstacle_count", 1), ("obstacle_normal", 8),
     ("obstacle_offset", 4), ("obstacle_speed", 4), ("obstacle_disc", 20)],
)
# rest: barrier, flags, active_rows (f64 and u64s of the same 8 bytes), then the obstacle rows.
Command = sample_type("Command", [("tau_v", 3), ("tau", 3), ("nominal_tau_v", 3), ("rest", 11)])


def ports(node, name, kind):
    service = node.service_builder(iox2.ServiceName.new(name)).publish_subscribe(kind).open_or_create()
    return service.publisher_builder().create(), service.subscriber_builder().create()


def main():
    steps = int(sys.argv[1]) if len(sys.argv) > 1 else 20000
    iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
    node = iox2.NodeBuilder.new().create(iox2.ServiceType.Ipc)
    run = f"bench-py-{time.time_ns()}"
    pairs = {k.__name__: ports(node, f"{run}/{k.__name__}", k) for k in (Tick, Estimate, Reference, Command)}
    times = []
    repetitions = 5
    for _ in range(repetitions):
        spent = 0.0
        for k in range(steps):
            for kind in (Tick, Reference, Estimate):  # the other processes' side, not timed
                pub, _ = pairs[kind.__name__]
                pub.loan_uninit().write_payload(kind(step=k)).send()
            start = time.perf_counter()
            arrays = []
            for kind in (Tick, Reference, Estimate):  # the controller's side
                _, sub = pairs[kind.__name__]
                payload = sub.receive().payload().contents
                arrays.append(np.array(payload.q if hasattr(payload, "q") else payload.tau_v))
            pub, sub = pairs["Command"]
            pub.loan_uninit().write_payload(Command(step=k)).send()
            spent += time.perf_counter() - start
            sub.receive()
        times.append(spent / steps * 1e6)
    print(f"pure Python on iceoryx2: {statistics.median(times):.1f} us per step for the "
          f"controller's side (3 receives, 3 array copies, 1 send) "
          f"[{', '.join(f'{t:.1f}' for t in times)}]")
    command = "python3 python/bench/pure_python_transport.py" + "".join(f" {a}" for a in sys.argv[1:])
    write_record("pure_python_transport", command, {
        "us_per_step": f"{statistics.median(times):.1f}",
        "steps": str(steps),
        "runs": str(repetitions),
    })


if __name__ == "__main__":
    main()
