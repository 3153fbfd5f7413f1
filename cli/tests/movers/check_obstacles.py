"""Reads the `/obstacles` channel of a run's MCAP file with the PyPI `mcap` reader and decodes
it with Foxglove's own precompiled `SceneUpdate` class (`foxglove-schemas-protobuf`), not with
the descriptor the file carries. Prints, as JSON, the channel's schema and per message its log
time and each entity's id, cylinder centre and size, for cli/tests/movers.rs to check."""

import json
import sys

from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from mcap.reader import make_reader


def main(path):
    schema_name, messages = None, []
    with open(path, "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages(topics=["/obstacles"]):
            schema_name = schema.name
            update = SceneUpdate()
            update.ParseFromString(message.data)
            entities = [
                {
                    "id": e.id,
                    "centre": [c.pose.position.x, c.pose.position.y, c.pose.position.z],
                    "size": [c.size.x, c.size.y, c.size.z],
                }
                for e in update.entities
                for c in e.cylinders
            ]
            messages.append({"log_time_ns": message.log_time, "entities": entities})
    json.dump({"schema": schema_name, "messages": messages}, sys.stdout)


if __name__ == "__main__":
    main(sys.argv[1])
