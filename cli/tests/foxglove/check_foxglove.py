"""Reads a run's MCAP file with the PyPI `mcap` reader and decodes its Foxglove channels with
Foxglove's own precompiled classes (`foxglove-schemas-protobuf`), not with the descriptors the
file carries; our channels are decoded with their stored schemas (`mcap-protobuf-support`).
Prints what cli/tests/foxglove.rs asserts, as JSON."""

import hashlib
import json
import math
import sys

from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.Log_pb2 import Log
from foxglove_schemas_protobuf.PosesInFrame_pb2 import PosesInFrame
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

FOXGLOVE = {"/tf": FrameTransforms, "/scene": SceneUpdate, "/pose": PosesInFrame, "/log": Log}


def stamp_ns(stamp):
    return stamp.seconds * 1_000_000_000 + stamp.nanos


def main(path):
    truth = {}  # log time -> (x, y)
    events = []
    tf, poses, scene_ids, logs = [], [], set(), []
    schemas, counts, sizes = {}, {}, {}
    digests = {topic: hashlib.sha256() for topic in FOXGLOVE}  # per channel, in its order
    decoders = DecoderFactory()
    decode_of = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        scene = [json.loads(m.metadata["json"]) for m in reader.iter_metadata()
                 if m.name == "ballbot.scene"]
        for channel in summary.channels.values():
            schemas[channel.topic] = summary.schemas[channel.schema_id].name
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            topic = channel.topic
            counts[topic] = counts.get(topic, 0) + 1
            # A message record: opcode, length, channel id, sequence, two times, data.
            sizes[topic] = sizes.get(topic, 0) + 1 + 8 + 2 + 4 + 8 + 8 + len(message.data)
            if topic in FOXGLOVE:
                digest = digests[topic]
                digest.update(message.log_time.to_bytes(8, "little"))
                digest.update(len(message.data).to_bytes(8, "little") + message.data)
                decoded = FOXGLOVE[topic].FromString(message.data)
            elif topic in ("/truth", "/event"):
                if channel.id not in decode_of:
                    decode_of[channel.id] = decoders.decoder_for(channel.message_encoding, schema)
                decoded = decode_of[channel.id](message.data)
            else:
                continue
            t = message.log_time
            if topic == "/truth":
                truth[t] = (decoded.q[0], decoded.q[1])
            elif topic == "/event":
                events.append({"time": t, "kind": decoded.kind, "text": decoded.text})
            elif topic == "/tf":
                for x in decoded.transforms:
                    assert stamp_ns(x.timestamp) == t, "the transform's timestamp is its log time"
                    tr, q = x.translation, x.rotation
                    tf.append({"time": t, "parent": x.parent_frame_id, "child": x.child_frame_id,
                               "translation": [tr.x, tr.y, tr.z],
                               "rotation_norm": math.sqrt(q.x**2 + q.y**2 + q.z**2 + q.w**2)})
            elif topic == "/pose":
                assert len(decoded.poses) == 1
                p = decoded.poses[0].position
                poses.append({"time": t, "frame": decoded.frame_id, "position": [p.x, p.y, p.z]})
            elif topic == "/scene":
                for e in decoded.entities:
                    scene_ids.add(e.id)
            elif topic == "/log":
                level = Log.Level.Name(decoded.level)
                logs.append({"time": t, "level": level, "message": decoded.message})
    # The world -> ball translation against /truth's x, y at the same log time.
    ball = [x for x in tf if x["parent"] == "world" and x["child"] == "ball"]
    offsets = [math.hypot(x["translation"][0] - truth[x["time"]][0],
                          x["translation"][1] - truth[x["time"]][1]) for x in ball]
    foxglove_bytes = sum(sizes.get(t, 0) for t in FOXGLOVE)
    json.dump({
        "schemas": schemas,
        "counts": counts,
        "frames": sorted({(x["parent"], x["child"]) for x in tf}),
        "ball_transforms": len(ball),
        "ball_heights": sorted({x["translation"][2] for x in ball}),
        "max_ball_offset": max(offsets),
        "ball_travel": max(math.hypot(*x["translation"][:2]) for x in ball),
        "max_rotation_norm_error": max(abs(x["rotation_norm"] - 1.0) for x in tf),
        "pose_frames": sorted({p["frame"] for p in poses}),
        "max_pose_offset": max(math.hypot(p["position"][0] - truth[p["time"]][0],
                                          p["position"][1] - truth[p["time"]][1]) for p in poses),
        "scene_ids": sorted(scene_ids),
        "scene_obstacles": len(scene[0]["obstacles"]),
        "ball_radius": scene[0]["params"]["r_b"],
        "events": events,
        "logs": logs,
        "foxglove_bytes": foxglove_bytes,
        "other_message_bytes": sum(sizes.values()) - foxglove_bytes,
        "foxglove_digests": {topic: d.hexdigest() for topic, d in digests.items()},
    }, sys.stdout)


if __name__ == "__main__":
    main(sys.argv[1])
