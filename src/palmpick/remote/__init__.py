"""Remote operation over Eclipse Zenoh: the operator's station and the robot's station (docs/remote.md).

keys.py      the key expressions (what crosses the network, where)
messages.py  the envelope (sender, session, sequence number, timestamp) and the bodies, encoded as JSON
freshness.py stale / reordered / duplicated hand data is dropped, never acted on
lease.py     one operator per robot at a time; released on exit or expiry
watchdog.py  the robot holds within a bounded time of the operator falling silent
config.py    the [remote] section of the robot config
zsession.py  Zenoh sessions: explicit endpoints, no multicast scouting, TLS, access control
pki.py       a throwaway certificate authority and certificates (tests, first deployments)
robot_station.py / operator_station.py   the two halves of the control loop on either side of the link
docs/remote.md describes the wire and the set-up of a real deployment.
"""
