/* ik_lane's closed form (ik_kernel.h) for four targets at once, in GCC's vector extensions: the same
 * operations on each candidate, lane by lane, with masks for its conditions (ik_lane4 says which candidate
 * each lane takes). Compiled for AVX2+FMA (one ymm register per vector) and for plain x86-64 (two xmm
 * registers) in ik.c, chosen by the CPU's features. */
#ifndef PALMPICK_IK_LANE4_H
#define PALMPICK_IK_LANE4_H

#include "ik_kernel.h"

typedef double v4d __attribute__((vector_size(32)));
typedef long long v4m __attribute__((vector_size(32))); /* a lane mask: -1 true, 0 false */

#define V4(s) ((v4d){(s), (s), (s), (s)})
#define SEL(m, a, b) ((v4d)(((m) & (v4m)(a)) | (~(m) & (v4m)(b))))
#define SIGNBIT ((v4m){INT64_MIN, INT64_MIN, INT64_MIN, INT64_MIN})

IK_INLINE v4d v4_abs(v4d a) {
  return (v4d)((v4m)a & ~SIGNBIT);
}
IK_INLINE v4d v4_xor(v4d a, v4m bits) {
  return (v4d)((v4m)a ^ bits);
}
IK_INLINE v4d v4_and(v4m m, v4d a) {
  return (v4d)(m & (v4m)a);
}
IK_INLINE v4d v4_sqrt(v4d a) {
  v4d r;
  for (int k = 0; k < 4; ++k) r[k] = __builtin_sqrt(a[k]);
  return r;
}
IK_INLINE v4d v4_rint(v4d a) {
  v4d r;
  for (int k = 0; k < 4; ++k) r[k] = __builtin_nearbyint(a[k]);
  return r;
}
IK_INLINE int v4_any(v4m m) {
  return (m[0] | m[1] | m[2] | m[3]) != 0;
}

/* ik_atan2 on four lanes: the octant's sign bits and k pi/4 from masks, beside the division */
IK_INLINE v4d v4_atan2(v4d y, v4d x) {
  v4m sx = (v4m)x & SIGNBIT, sy = (v4m)y & SIGNBIT;
  v4d ay = v4_abs(y), ax = v4_abs(x);
  v4m swap = ay > ax;
  v4d mn = SEL(swap, ax, ay), mx = SEL(swap, ay, ax);
  v4m mid = mn > IK_TAN_PI8 * mx;
  v4m ss = swap & SIGNBIT;
  v4d num = v4_xor(SEL(mid, mn - mx, mn), sx ^ ss);
  v4d den = SEL(mx == 0.0, V4(1.0), SEL(mid, mn + mx, mx));
  v4d k = v4_xor(v4_and(mid, V4(1.0)), ss) + v4_and(swap, V4(2.0));
  k = v4_xor(k, sx) + v4_and(sx != 0, V4(4.0));
  v4d chi = k * IK_PIO4, clo = (k * IK_PIO4 - chi) + k * IK_PIO4_LO;
  v4d t = num / den;
  v4d z = t * t, z2 = z * z, z4 = z2 * z2, z8 = z4 * z4;
  return v4_xor(chi + ((t + clo) - (t * z) * IK_ATAN_POLY(z, z2, z4, z8)), sy);
}

IK_INLINE v4d v4_wrap(v4d a) {
  v4d w = a - 360.0 * v4_rint(a * (1.0 / 360.0));
  w = SEL(w > 180.0, w - 360.0, w);
  return SEL(w <= -180.0, w + 360.0, w);
}

IK_INLINE v4d v4_wrap_near(v4d a) {
  v4d w = SEL(a > 180.0, a - 360.0, a);
  return SEL(w <= -180.0, w + 360.0, w);
}

IK_INLINE v4m v4_inside(v4d v, double lo, double hi) {
  return (v >= lo - IK_EPS) & (v <= hi + IK_EPS);
}

/* Steps 1 and 3 on the elbow, before theta2 is known */
IK_INLINE v4m v4_elbow_ok(v4d q2, const ik_params* P) {
  return (v4_abs(q2) <= P->t3max + IK_EPS) & v4_inside(q2, -P->t3max, 0.0) &
         v4_inside(q2, P->lim[4], P->lim[5]);
}

/* ik_lane for four targets: the lanes done (q0..q3 hold their joints) and, in *again, the lanes that have
 * more than one candidate, for ik_lane to solve one by one; the rest need ik_exact.
 *
 * One pass computes one candidate in every lane, its waist and elbow signs chosen per lane by masks: the
 * waist angle of eq. (6) that points the same way as the middle of the waist's range (the one that passes
 * where only one can: a test on px, py, known long before atan2(py, px) is) and the elbow on the side of
 * theta3's range (a constant), so that neither waits for an atan2 and the three atan2 of a target run side
 * by side. The waist and elbow checks (steps 1 and 3) then decide whether that candidate counts and
 * whether the lane has another one: its other waist angle or its other elbow passing them too (a waist
 * range wider than half a turn or a target on its edge; theta3 within the tolerance of 0 on this arm),
 * where ik_lane then evaluates every candidate of the lane in the paper's order. A vector whose lanes want
 * different waist angles (the arm reaching back over its base, theta2 > 90 deg, in some of them) costs one
 * pass, not two, and the loop has no branch that depends on the data. */
IK_INLINE v4m ik_lane4(v4d px, v4d py, v4d pz, v4d ref0, v4d ref1, v4d ref2, v4d ref3, const ik_params* P,
                       v4d* q0o, v4d* q1o, v4d* q2o, v4d* q3o, v4m* again) {
  v4d r = v4_sqrt(px * px + py * py);
  v4m special = (v4_abs(px) < 1e-15) & (v4_abs(py) < 1e-15);
  if (P->snap > 0.5) special |= (px == 0.0) | (v4_abs(py) >= P->tpi * v4_abs(px));
  v4d base = v4_atan2(py, px) * IK_DEG;
  v4d B = P->Bconst + pz;
  const double tol2 = P->fktol * P->fktol;
  v4d q0w[2] = {v4_wrap_near(base) - P->off[0], v4_wrap_near(base + 180.0) - P->off[0]};
  v4m wok[2] = {v4_inside(q0w[0], P->wlo, P->whi) & v4_inside(q0w[0], P->lim[0], P->lim[1]),
                v4_inside(q0w[1], P->wlo, P->whi) & v4_inside(q0w[1], P->lim[0], P->lim[1])}; /* (3) */
  v4m w1 = px * P->wmid_c + py * P->wmid_s < 0.0; /* the lanes on waist angle 1 */
  v4m flip = w1 & SIGNBIT;
  v4d q0 = SEL(w1, q0w[1], q0w[0]);
  v4m waist = (v4m)SEL(w1, (v4d)wok[1], (v4d)wok[0]), other_waist = (v4m)SEL(w1, (v4d)wok[0], (v4d)wok[1]);
  v4d A = v4_xor(r, flip) - P->a3c; /* eq. (7): px c1 + py s1 = +-r */
  v4d rho2 = A * A + B * B;
  v4d c3 = (rho2 - P->a1sq_a2sq) * P->inv2a1a2; /* eq. (11) */
  v4m reach = (c3 >= -1.0 - IK_C3_ROUNDING) & (c3 <= 1.0 + IK_C3_ROUNDING);
  v4d rho_inv = 1.0 / rho2;
  c3 = SEL(c3 > 1.0, V4(1.0), SEL(c3 < -1.0, V4(-1.0), c3));
  v4d one_c = 1.0 - c3 * c3;
  v4d s3abs = v4_sqrt(SEL(one_c > 0.0, one_c, V4(0.0))); /* eq. (12) */
  v4d t3abs = v4_atan2(s3abs, c3);
  v4d k1 = P->a2 * c3 + P->a1;
  v4m down = P->elbow_up ? (v4m){0, 0, 0, 0} : SIGNBIT; /* the elbow: -|theta3| or +|theta3| */
  v4d t3 = v4_xor(t3abs, down), s3 = v4_xor(s3abs, down);
  v4d q2 = t3 * IK_DEG - P->off[2], q2other = -t3 * IK_DEG - P->off[2];
  v4m ok = waist & reach & v4_elbow_ok(q2, P); /* (3) the waist, (1) and (3) the elbow */
  v4d k2 = P->a2 * s3;
  v4d Y = k1 * B - k2 * A, X = k1 * A + k2 * B;
  v4d t2 = v4_atan2(Y, X); /* eqs. (15)-(16), corrected */
  v4d q1 = t2 * IK_DEG - P->off[1];
  v4d q3 = v4_wrap_near((P->phi - t2 - t3) * IK_DEG) - P->off[3]; /* |phi| <= pi (Solver) */
  ok &= v4_inside(q3, P->lim[6], P->lim[7]) & v4_inside(q1, 0.0, 180.0) &
        v4_inside(q1, P->lim[2], P->lim[3]); /* (1) the wrist, (3) theta2 */
  /* (2) eq. (1) from this candidate's pairs (ik_lane) */
  v4d c2 = X * rho_inv, s2 = Y * rho_inv;
  v4d c23 = c2 * c3 - s2 * s3, s23 = s2 * c3 + c2 * s3;
  v4d reachv = P->a3c + P->a2 * c23 + P->a1 * c2;
  v4d eh = v4_xor(reachv, flip) - r, ez = P->zc + P->a2 * s23 + P->a1 * s2 - pz;
  ok &= eh * eh + ez * ez <= tol2;
  /* (4): the nearest of one candidate is itself; its distance is the one the choice would compare (a
     reference with a NaN fails it) */
  v4d dw = v4_wrap(q0 - ref0);
  v4d d = dw * dw + (q1 - ref1) * (q1 - ref1) + (q2 - ref2) * (q2 - ref2) + (q3 - ref3) * (q3 - ref3);
  ok &= d < 1e300;
  *again = (other_waist | (waist & reach & v4_elbow_ok(q2other, P))) & ~special;
  *q0o = q0, *q1o = q1, *q2o = q2, *q3o = q3;
  return ok & ~special & ~*again;
}

#endif
