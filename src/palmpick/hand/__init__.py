"""Hand input: HandFrame and the sources that produce it (Leap WebSocket, LeapC, replay, synthetic)."""
