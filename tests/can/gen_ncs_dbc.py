#!/usr/bin/env python3
"""Writes msgs/ncs.dbc from the layout in transport/can/include/ncs/can/codec.hpp (default ids).

test_can_dbc checks the result against the codec, so edit both together:
    tests/can/gen_ncs_dbc.py > msgs/ncs.dbc
"""

LINKS = [  # name, classic base id, FD base id, what the elements are
    ("ACTUATION", 0x100, 0x180, "u (m inputs)"),
    ("SENSOR", 0x110, 0x190, "y (p outputs), then u_applied (m inputs)"),
    ("ESTIMATE", 0x120, 0x1A0, "x_hat (n states)"),
]
IDS_PER_LINK = 16
FD_ELEMENTS = 14
SCALE = 0.001

out = []
w = out.append
w('VERSION "ncs-testbed 1"')
w("")
w("NS_ :")
for ns in ("CM_", "BA_DEF_", "BA_", "VAL_", "BA_DEF_DEF_", "SIG_VALTYPE_"):
    w("\t" + ns)
w("")
w("BS_:")
w("")
w("BU_: PLANT ESTIMATOR CONTROLLER")
w("")
senders = {"ACTUATION": "CONTROLLER", "SENSOR": "PLANT", "ESTIMATE": "ESTIMATOR"}
receivers = {"ACTUATION": "PLANT", "SENSOR": "ESTIMATOR", "ESTIMATE": "CONTROLLER"}
comments, values, valtypes, fd_ids = [], [], [], []


def header(msg_id, rx, with_flags, fd):
    w(f' SG_ SEQ : 0|8@1+ (1,0) [0|255] "" {rx}')
    w(f' SG_ AUTH : 15|24@0+ (1,0) [0|16777215] "" {rx}')
    comments.append(f'CM_ SG_ {msg_id} SEQ "Sample index k mod 256; the E2E alive counter and the SecOC truncated freshness value";')
    comments.append(f'CM_ SG_ {msg_id} AUTH "protection none: 0; e2e: CRC-8 SAE J1850 in the first byte, then 0; secoc: 24-bit truncated AES-128-CMAC";')
    if with_flags:
        w(f' SG_ FLAGS : 32|16@1+ (1,0) [0|65535] "" {rx}')
        comments.append(f'CM_ SG_ {msg_id} FLAGS "SampleFlags: bit 0 saturated, bit 1 safe input, bit 2 alarm";')
    if fd:
        w(f' SG_ RESERVED : 48|16@1+ (1,0) [0|0] "" {rx}')


for name, base, fd_base, what in LINKS:
    tx, rx = senders[name], receivers[name]
    for f in range(IDS_PER_LINK):  # classic: frame 0 = FLAGS + e0, frame f = e(2f-1), e(2f)
        msg_id = base + f
        w(f"BO_ {msg_id} NCS_{name}_{f}: 8 {tx}")
        header(msg_id, rx, f == 0, False)
        slots = [(48, 0)] if f == 0 else [(32, 2 * f - 1), (48, 2 * f)]
        for start, e in slots:
            w(f' SG_ E{e} : {start}|16@1- ({SCALE:g},0) [-32.767|32.767] "" {rx}')
            values.append(f'VAL_ {msg_id} E{e} -32768 "NaN" ;')
        comments.append(f'CM_ BO_ {msg_id} "{name.lower()} link, classic frame {f}: elements E_i of {what}, int16 x {SCALE:g}, -32768 = NaN (and padding), saturated at +-32767";')
        w("")
    for f in range(IDS_PER_LINK):  # FD: FLAGS, RESERVED, then up to 14 float32
        msg_id = fd_base + f
        fd_ids.append(msg_id)
        w(f"BO_ {msg_id} NCS_{name}_FD_{f}: 64 {tx}")
        header(msg_id, rx, True, True)
        for i in range(FD_ELEMENTS):
            e = FD_ELEMENTS * f + i
            w(f' SG_ E{e} : {64 + 32 * i}|32@1- (1,0) [-3.4E+38|3.4E+38] "" {rx}')
            valtypes.append(f"SIG_VALTYPE_ {msg_id} E{e} : 1;")
        comments.append(f'CM_ BO_ {msg_id} "{name.lower()} link, CAN FD frame {f}: elements E_i of {what}, float32; the frame is as long as its elements need (8 + 4 x count, rounded up to an FD length)";')
        w("")

w('CM_ "ncs-testbed loop links over CAN (docs/can.md). Ids are the defaults; a scenario may move a link\'s block of 16 ids with [links.NAME] id. Elements E_i are the sample\'s vector a then b.";')
out.extend(comments)
w('BA_DEF_ BO_ "VFrameFormat" ENUM "StandardCAN","ExtendedCAN","reserved","J1939PG","reserved","reserved","reserved","reserved","reserved","reserved","reserved","reserved","reserved","reserved","StandardCAN_FD","ExtendedCAN_FD";')
w('BA_DEF_DEF_ "VFrameFormat" "StandardCAN";')
for msg_id in fd_ids:
    w(f'BA_ "VFrameFormat" BO_ {msg_id} 14;')
out.extend(values)
out.extend(valtypes)
print("\n".join(out))
