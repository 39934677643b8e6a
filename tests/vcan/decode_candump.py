#!/usr/bin/env python3
"""Decodes a `candump -L` log with msgs/ncs.dbc (cantools): one line per frame,
"ID SIGNAL=VALUE ...", values as cantools gives them (NaN choices as the word NaN).

    decode_candump.py DBC LOG
"""
import sys

import cantools

db = cantools.database.load_file(sys.argv[1], strict=True)
for line in open(sys.argv[2]):
    parts = line.split()
    if len(parts) < 3:
        continue
    can_id, sep, data = parts[2].partition("##" if "##" in parts[2] else "#")
    if sep == "##":
        data = data[1:]  # the FD flags nibble
    frame_id = int(can_id, 16)
    try:
        signals = db.decode_message(frame_id, bytes.fromhex(data), allow_truncated=True)
    except KeyError:
        continue
    print(f"{frame_id:X} " + " ".join(f"{k}={v}" for k, v in signals.items()))
