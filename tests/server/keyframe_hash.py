#!/usr/bin/env python3
"""Computes a keyframe's state hash from docs/determinism.md alone.

Reads one umwelt.v1.Keyframe in protobuf JSON (as a watcher receives it in
the tick stream, `StreamTicks`) and prints the state hash that the page's
table of fields gives, as 16 hex digits, then the keyframe's own state_hash
the same way. It knows nothing of umwelt's code: only the page, and the
field names of proto/umwelt/v1/world.proto.

    /usr/bin/python3 keyframe_hash.py KEYFRAME.json
"""
import json
import struct
import sys

MASK = (1 << 64) - 1
HEADINGS = {"HEADING_NORTH": 0, "HEADING_EAST": 1, "HEADING_SOUTH": 2, "HEADING_WEST": 3}


def fnv1a64(data, h=0xCBF29CE484222325):
    for b in data:
        h = ((h ^ b) * 0x100000001B3) & MASK
    return h


def body_fields(body):
    score = body.get("score", {})
    # A scoped body's score.reward is its reward_sum; an enactive body's
    # score.reward is 0 and the hash covers reward_sum.
    reward = body.get("rewardSum", score.get("reward", 0.0))
    pos = body.get("position", {})
    return (
        struct.pack("<B", 1 if body.get("active", False) else 0)
        + struct.pack("<ii", int(pos.get("x", 0)), int(pos.get("y", 0)))
        + struct.pack("<B", HEADINGS[body["heading"]])
        + struct.pack("<QQQQ", *(int(score.get(k, 0)) for k in ("food", "bumps", "steps", "idles")))
        + struct.pack("<d", float(reward))
    )


def state_hash(kf):
    width = int(kf["width"])
    fingerprint = fnv1a64(kf["mazeText"].encode())  # the canonical text
    data = struct.pack("<QQQ", fingerprint, int(kf.get("tick", 0)), len(kf.get("bodies", [])))
    for body in kf.get("bodies", []):
        data += body_fields(body)
    cells = sorted(int(p.get("y", 0)) * width + int(p.get("x", 0)) for p in kf.get("food", []))
    data += struct.pack("<Q", len(cells)) + b"".join(struct.pack("<q", c) for c in cells)
    data += b"".join(struct.pack("<Q", int(w)) for w in kf["rngState"])
    return fnv1a64(data)


def main(argv):
    if len(argv) != 2:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    with open(argv[1], encoding="utf-8") as f:
        kf = json.load(f)
    print(f"{state_hash(kf):016x}")
    print(f"{int(kf['stateHash']):016x}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
