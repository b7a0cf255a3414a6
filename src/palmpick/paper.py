"""Numbers printed in Chen et al. (2024), kept verbatim so palmpick can stand beside them.

Where a printed number is a slip, it stays as printed here; docs/paper-notes.md says why it is wrong.
"""

from __future__ import annotations

# Table 2: terminal positions (m), a randomly selected solution and the optimised one (deg).
TABLE2 = {
    "A": {
        "p": (-0.45, 0.01, 0.05),
        "random": (178.7, -33.5, 70.3, -36.8),
        "optimised": (178.7, 32.4, -70.3, -37.9),
    },
    "B": {
        "p": (-0.35, 0.23, 0.25),
        "random": (146.7, 59.5, -51.6, -7.9),
        "optimised": (146.7, 59.5, -51.6, -7.9),
    },
    "C": {
        "p": (0.01, 0.37, 0.35),
        "random": (88.5, 45.1, 15.1, -60.2),
        "optimised": (88.5, 59.4, -15.1, -44.3),
    },
    "D": {
        "p": (0.28, 0.28, 0.25),
        "random": (45.0, 7.9, 63.2, -71.1),
        "optimised": (45.0, 67.2, -63.2, -4.0),
    },
    "E": {
        "p": (0.25, 0.01, 0.15),
        "random": (2.3, -18.5, 134.8, 116.4),
        "optimised": (2.3, 101.2, -134.8, 33.7),
    },
}
# 2.6: the elbow's rotation from A to B with each set of solutions
A_TO_B_ELBOW_DEG = {"optimised": 18.7, "random": 121.9}

# Table 3: static fluctuation range (mm) at six places; columns X, Z, Y as printed.
TABLE3_ROWS = [
    (3.1250, 3.2914, 4.0960),
    (2.2770, 1.1648, 1.3810),
    (2.2770, 1.1648, 2.8670),
    (1.6297, 1.1404, 0.9140),
    (1.2998, 0.7421, 1.3270),
    (2.6260, 1.1946, 1.0130),
]
TABLE3_AVERAGE_PRINTED = (2.0528, 1.4385, 1.9330)
DEAD_ZONE_MM = {"x": 2.0, "z": 1.4, "y": 1.9}

# Table 4 / section 3: the field test's averages.
RESPONSE_MS_MEAN = 74.4
DOUBLE_TAP_MS_MEAN = 332
TARGETING_S_MEAN = 8.3
GESTURE_ACCURACY = 0.967
