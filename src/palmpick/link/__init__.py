"""The host <-> lower-computer link: the line protocol of docs/protocol.md and its serial transport.

codec.py builds and parses lines (CRC-16/CCITT-FALSE, sequence numbers, maximum length); params.py turns a
robot config into the parameter lines the board gets at connect and the hash it must answer with;
transport.py runs requests over pyserial with timeouts, safe retries and reconnects.
"""
