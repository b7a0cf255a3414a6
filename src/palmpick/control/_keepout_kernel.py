"""Compiled (numba) keep-out test: the same sampled capsules as keepout.KeepOut.points(), no temporaries.

Per pose: the link chain of eq. (1) in the waist plane, each segment sampled at fixed fractions, every
sample tested against the ground and the inflated boxes. Returns per pose -1 (clear), 0 (ground) or
1 + the index of the first box entered.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def violations(q_deg, offsets_rad, lengths, seg, frac, d1, ground_z, lo, hi, out):
    n_boxes = lo.shape[0]
    for k in range(q_deg.shape[0]):
        t1 = math.radians(q_deg[k, 0]) + offsets_rad[0]
        c = math.radians(q_deg[k, 1]) + offsets_rad[1]
        cum = np.empty(4)
        cum[0] = c
        cum[1] = cum[0] + math.radians(q_deg[k, 2]) + offsets_rad[2]
        cum[2] = cum[1] + math.radians(q_deg[k, 3]) + offsets_rad[3]
        cum[3] = cum[2]
        r0 = np.empty(4)
        z0 = np.empty(4)
        dr = np.empty(4)
        dz = np.empty(4)
        r, z = 0.0, d1
        for s in range(4):
            r0[s], z0[s] = r, z
            dr[s] = lengths[s] * math.cos(cum[s])
            dz[s] = lengths[s] * math.sin(cum[s])
            r += dr[s]
            z += dz[s]
        ct, st = math.cos(t1), math.sin(t1)
        code = -1
        for m in range(seg.shape[0]):
            s = seg[m]
            rr = r0[s] + frac[m] * dr[s]
            pz = z0[s] + frac[m] * dz[s]
            if pz < ground_z:
                code = 0
                break
            px, py = ct * rr, st * rr
            for b in range(n_boxes):
                if lo[b, 0] < px < hi[b, 0] and lo[b, 1] < py < hi[b, 1] and lo[b, 2] < pz < hi[b, 2]:
                    if code == -1 or 1 + b < code:
                        code = 1 + b
        out[k] = code
    return out
