#!/usr/bin/env python3
"""Reads an Umwelt recording knowing nothing of umwelt's schema.

Everything it decodes comes from the FileDescriptorSet embedded in the file's
preamble (proto/umwelt/v1/recording.proto and docs/recordings.md describe the
format), so it needs only Debian's python3-protobuf:

    /usr/bin/python3 read_recording.py FILE

It prints the session, its agents, the number of ticks, the last state hash
and whether the recording is complete; exit 0, or 2 with a message when the
file is not a readable recording.
"""
import struct
import sys

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

BLOCK_SIZE = 32768
HEADER_SIZE = 7
FULL, FIRST, MIDDLE, LAST = 1, 2, 3, 4


def _crc32c_table():
    table = []
    for i in range(256):
        c = i
        for _ in range(8):
            c = (c >> 1) ^ 0x82F63B78 if c & 1 else c >> 1
        table.append(c)
    return table


_TABLE = _crc32c_table()


def crc32c(data, crc=0):
    c = crc ^ 0xFFFFFFFF
    for b in data:
        c = _TABLE[(c ^ b) & 0xFF] ^ (c >> 8)
    return c ^ 0xFFFFFFFF


def unmask(masked):
    rot = (masked - 0xA282EAD8) & 0xFFFFFFFF
    return ((rot >> 17) | (rot << 15)) & 0xFFFFFFFF


def records(data):
    """Returns ([(offset, payload)] of the logical records, the offset of a
    torn tail or None); raises ValueError naming the offset of corruption."""
    out = []
    pos = 0
    partial = None
    partial_at = 0
    while pos < len(data):
        left_in_block = BLOCK_SIZE - pos % BLOCK_SIZE
        if left_in_block < HEADER_SIZE:
            pos += left_in_block  # the writer's zero trailer
            continue
        if pos + HEADER_SIZE > len(data):
            return out, (partial_at if partial is not None else pos)
        masked, length, kind = struct.unpack_from("<IHB", data, pos)
        if HEADER_SIZE + length > left_in_block:
            if pos + left_in_block >= len(data):
                return out, (partial_at if partial is not None else pos)
            raise ValueError("byte offset %d: bad record length" % pos)
        if pos + HEADER_SIZE + length > len(data):
            return out, (partial_at if partial is not None else pos)
        body = data[pos + 6:pos + HEADER_SIZE + length]
        if crc32c(body) != unmask(masked):
            raise ValueError("byte offset %d: checksum mismatch" % pos)
        payload = data[pos + HEADER_SIZE:pos + HEADER_SIZE + length]
        if kind == FULL and partial is None:
            out.append((pos, payload))
        elif kind == FIRST and partial is None:
            partial, partial_at = bytearray(payload), pos
        elif kind == MIDDLE and partial is not None:
            partial += payload
        elif kind == LAST and partial is not None:
            partial += payload
            out.append((partial_at, bytes(partial)))
            partial = None
        else:
            raise ValueError("byte offset %d: record type %d out of order"
                             % (pos, kind))
        pos += HEADER_SIZE + length
    return out, (partial_at if partial is not None else None)


def message_class(pool, name):
    desc = pool.FindMessageTypeByName(name)
    if hasattr(message_factory, "GetMessageClass"):
        return message_factory.GetMessageClass(desc)
    return message_factory.MessageFactory(pool).GetPrototype(desc)


def main(argv):
    if len(argv) != 2:
        print("usage: read_recording.py FILE", file=sys.stderr)
        return 2
    with open(argv[1], "rb") as f:
        data = f.read()
    try:
        found, torn = records(data)
    except ValueError as e:
        print("damaged: %s" % e, file=sys.stderr)
        return 2
    if not found:
        print("not an Umwelt recording: no records", file=sys.stderr)
        return 2
    _, preamble = found[0]
    if preamble[:8] != b"UMWELTRC":
        print("not an Umwelt recording: bad magic", file=sys.stderr)
        return 2
    (version,) = struct.unpack_from("<I", preamble, 8)
    if version != 1:
        print("format version %d is not 1" % version, file=sys.stderr)
        return 2
    schema = descriptor_pb2.FileDescriptorSet.FromString(preamble[12:])
    pool = descriptor_pool.DescriptorPool()
    for file_proto in schema.file:  # dependencies come first
        pool.Add(file_proto)
    Header = message_class(pool, "umwelt.v1.RecordingHeader")
    Entry = message_class(pool, "umwelt.v1.RecordingEntry")

    entries = []
    header = None
    for _, payload in found[1:]:
        if header is None:
            header = Header.FromString(payload)
        else:
            entries.append(Entry.FromString(payload))
    if header is None:
        print("the file ends before its header", file=sys.stderr)
        return 2

    ticks = [e.tick for e in entries if e.WhichOneof("entry") == "tick"]
    ends = [e.end for e in entries if e.WhichOneof("entry") == "end"]
    joined = [e.joined.agent for e in entries
              if e.WhichOneof("entry") == "joined"]
    print("session %s" % header.session_id)
    print("format %d server %s protocol %s" %
          (header.format_version, header.server_version, header.protocol))
    print("config seed %d tick_limit %d maze %s" %
          (header.config.seed, header.config.tick_limit,
           header.config.maze.WhichOneof("source")))
    print("agents %d" % len(joined or header.agents))
    for a in joined or header.agents:
        print("  %s %s" % (a.agent_id, a.body.WhichOneof("kind")))
    print("ticks %d" % len(ticks))
    if ticks:
        print("last tick %d" % ticks[-1].tick)
        print("last state_hash %d" % ticks[-1].state_hash)
        for s in ticks[-1].scores:
            print("  %s food %d bumps %d" % (s.agent_id, s.food, s.bumps))
    if torn is not None:
        print("warning: the file ends inside a record at byte offset %d"
              % torn, file=sys.stderr)
    print("complete %s" % ("yes" if ends and torn is None else "no"))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
