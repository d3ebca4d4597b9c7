#!/usr/bin/env python3
"""Re-encodes every message of a ROS 2 MCAP recording with mcap-ros2-support's own decoder
and writer: an independent CDR implementation, for the Rust interop test.

Topics, schema texts (as read from IN), log and publish times, sequence numbers and message
content are preserved; the bytes are not (they are produced by the Python encoder).

Usage: rewrite_recording.py IN.mcap OUT.mcap
"""
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from mcap_ros2.writer import Writer


def main(src, dst):
    schemas = {}
    count = 0
    with open(src, "rb") as f_in, open(dst, "wb") as f_out:
        reader = make_reader(f_in, decoder_factories=[DecoderFactory()])
        writer = Writer(f_out)
        for schema, channel, message, msg in reader.iter_decoded_messages():
            if schema.name not in schemas:
                schemas[schema.name] = writer.register_msgdef(schema.name, schema.data.decode())
            writer.write_message(
                topic=channel.topic,
                schema=schemas[schema.name],
                message=msg,
                log_time=message.log_time,
                publish_time=message.publish_time,
                sequence=message.sequence,
            )
            count += 1
        writer.finish()
    print(f"rewrote {count} messages", file=sys.stderr)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
