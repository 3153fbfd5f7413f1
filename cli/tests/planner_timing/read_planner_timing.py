"""Reads the `/timing/planner/wall` channel of a run's MCAP file with the PyPI `mcap` reader and
its protobuf decoder (`mcap-protobuf-support`, from the schema the file carries). Prints, as
JSON, the channel's schema name and per message its step, sender, cycle and solve_ns, for
cli/tests/planner_timing.rs to check."""

import json
import sys

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory


def main(path):
    schema_name, messages = None, []
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, _, _, proto in reader.iter_decoded_messages(topics=["/timing/planner/wall"]):
            schema_name = schema.name
            messages.append(
                {
                    "step": proto.step,
                    "sender": proto.sender,
                    "cycle": proto.cycle,
                    "solve_ns": proto.solve_ns,
                }
            )
    json.dump({"schema": schema_name, "messages": messages}, sys.stdout)


if __name__ == "__main__":
    main(sys.argv[1])
