"""Hand input: HandFrame and the sources that produce it (docs/hand-input.md).

frame.py      HandFrame, Hand, Finger, InteractionBox (Leap mm, device microseconds)
parse.py      Leap JSON frame -> HandFrame; FrameError names the bad field
intake.py     FrameIntake (parse + order check + counts) and FrameStats, one per stream
fingers.py    finger types for protocol v1 data, which sends none
wire.py       the Leap WebSocket protocol as data: URLs, server profiles, per-version fields
fake_leap.py  a Leap service on loopback that plays a recording (`palmpick fake-leap`)
recording.py  JSONL of WebSocket messages (`palmpick record`)
config.py     the robot config's [hand] section
sources/      leap_ws (WebSocket), leapc (Ultraleap bindings), replay (+ formats, lz), synthetic/
"""
