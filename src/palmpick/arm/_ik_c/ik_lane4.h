/* ik_lane (ik_kernel.h) for four targets at once, in GCC's vector extensions: the same operations in the
 * same order, lane by lane, with masks for its conditions. Compiled for AVX2+FMA (one ymm register per
 * vector) and for plain x86-64 (two xmm registers) in ik.c, chosen by the CPU's features. */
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
IK_INLINE v4d v4_copysign(v4d mag, v4d sgn) {
  return (v4d)(((v4m)mag & ~SIGNBIT) | ((v4m)sgn & SIGNBIT));
}
IK_INLINE v4d v4_sqrt(v4d a) {
  v4d r;
  for (int k = 0; k < 4; ++k) r[k] = __builtin_sqrt(a[k]);
  return r;
}
IK_INLINE v4d v4_floor(v4d a) {
  v4d r;
  for (int k = 0; k < 4; ++k) r[k] = __builtin_floor(a[k]);
  return r;
}
IK_INLINE v4d v4_round(v4d a) {
  v4d r;
  for (int k = 0; k < 4; ++k) r[k] = __builtin_nearbyint(a[k]);
  return r;
}

IK_INLINE v4d v4_atan2(v4d y, v4d x) {
  const double PIO2 = 1.57079632679489661923, PIO4 = 7.85398163397448309616e-1;
  const double MOREBITS = 6.123233995736765886130e-17;
  const double PI = 3.14159265358979323846;
  v4d ay = v4_abs(y), ax = v4_abs(x);
  v4m swap = ay > ax;
  v4d mn = SEL(swap, ax, ay), mx = SEL(swap, ay, ax);
  v4m mid = mn > 0.66 * mx;
  v4d num = SEL(mid, mn - mx, mn);
  v4d den = SEL(mid, mn + mx, mx);
  den = SEL(den == 0.0, V4(1.0), den);
  v4d u = num / den;
  v4d z = u * u;
  v4d p =
      (((-8.750608600031904122785e-01 * z - 1.615753718733365076637e+01) * z - 7.500855792314704667340e+01) *
           z -
       1.228866684490136173410e+02) *
          z -
      6.485021904942025371773e+01;
  v4d q = ((((z + 2.485846490142306297962e+01) * z + 1.650270098316988542046e+02) * z +
            4.328810604912902668951e+02) *
               z +
           4.853903996359136964868e+02) *
              z +
          1.945506571482613964425e+02;
  v4d r = u + u * (z * p / q);
  r = SEL(mid, (PIO4 + r) + 0.5 * MOREBITS, r);
  r = SEL(swap, (PIO2 - r) + MOREBITS, r);
  r = SEL(((v4m)x & SIGNBIT) != 0, (PI - r) + 2.0 * MOREBITS, r);
  return v4_copysign(r, y);
}

IK_INLINE void v4_sincos(v4d x, v4d* s, v4d* c) {
  const double TWO_OVER_PI = 6.36619772367581343076e-1;
  const double P1 = 7.85398125648498535156e-1 * 2, P2 = 3.77489470793079817668e-8 * 2,
               P3 = 2.69515142907905952645e-15 * 2;
  v4d k = v4_round(x * TWO_OVER_PI);
  v4d r = ((x - k * P1) - k * P2) - k * P3;
  v4d z = r * r;
  v4d sp =
      (((((1.58962301576546568060e-10 * z - 2.50507477628578072866e-8) * z + 2.75573136213857245213e-6) * z -
         1.98412698295895385996e-4) *
            z +
        8.33333333332211858878e-3) *
           z -
       1.66666666666666307295e-1);
  v4d sr = r + r * z * sp;
  v4d cp =
      (((((-1.13585365213876817300e-11 * z + 2.08757008419747316778e-9) * z - 2.75573141792967388112e-7) * z +
         2.48015872888517045348e-5) *
            z -
        1.38888888888730564116e-3) *
           z +
       4.16666666666665929218e-2);
  v4d cr = 1.0 - 0.5 * z + z * z * cp;
  v4d q = k - 4.0 * v4_floor(k * 0.25);
  v4m odd = (q == 1.0) | (q == 3.0);
  v4d ss = SEL(odd, cr, sr), cc = SEL(odd, sr, cr);
  *s = SEL(q >= 2.0, -ss, ss);
  *c = SEL((q == 1.0) | (q == 2.0), -cc, cc);
}

IK_INLINE v4d v4_wrap(v4d a) {
  v4d w = a - 360.0 * v4_floor((a + 180.0) * (1.0 / 360.0));
  w = SEL(w >= 180.0, w - 360.0, w);
  w = SEL(w < -180.0, w + 360.0, w);
  return SEL(w == -180.0, V4(180.0), w);
}

IK_INLINE v4m v4_inside(v4d v, double lo, double hi) {
  return (v >= lo - IK_EPS) & (v <= hi + IK_EPS);
}

IK_INLINE int v4_any(v4m m) {
  return (m[0] | m[1] | m[2] | m[3]) != 0;
}

/* ik_lane for four targets: a mask of the lanes done (q0..q3 hold their joints); the rest need ik_exact.
 * A branch is skipped, as in ik_lane, only when it is rejected in all four lanes. */
IK_INLINE v4m ik_lane4(v4d px, v4d py, v4d pz, v4d ref0, v4d ref1, v4d ref2, v4d ref3, const ik_params* P,
                       v4d* q0o, v4d* q1o, v4d* q2o, v4d* q3o) {
  v4d r = v4_sqrt(px * px + py * py);
  v4m special = (v4_abs(px) < 1e-15) & (v4_abs(py) < 1e-15);
  if (P->snap > 0.5) special |= (px == 0.0) | (v4_abs(py) >= P->tpi * v4_abs(px));
  v4d base = v4_atan2(py, px) * IK_DEG;
  v4d B = P->Bconst + pz;
  v4d best = V4(1e300), nan = V4(NAN), b0 = nan, b1 = nan, b2 = nan, b3 = nan;
  for (int k = 0; k < 2; ++k) {
    v4d q0 = v4_wrap(base + 180.0 * k) - P->off[0];
    v4m waist = v4_inside(q0, P->wlo, P->whi) & v4_inside(q0, P->lim[0], P->lim[1]);
    if (!v4_any(waist)) continue;
    v4d A = (k ? -r : r) - P->a3 * P->cphi;
    v4d c3 = (A * A + B * B - P->a1sq_a2sq) * P->inv2a1a2;
    v4m reach = waist & (c3 >= -1.0 - IK_C3_ROUNDING) & (c3 <= 1.0 + IK_C3_ROUNDING);
    if (!v4_any(reach)) continue;
    c3 = SEL(c3 > 1.0, V4(1.0), SEL(c3 < -1.0, V4(-1.0), c3));
    v4d one_c = 1.0 - c3 * c3;
    v4d s3abs = v4_sqrt(SEL(one_c > 0.0, one_c, V4(0.0)));
    v4d t3abs = v4_atan2(s3abs, c3);
    v4d k1 = P->a2 * c3 + P->a1;
    for (int j = 0; j < 2; ++j) {
      v4d t3 = j ? t3abs : -t3abs;
      v4d q2 = t3 * IK_DEG - P->off[2];
      v4m ok = reach & (v4_abs(q2) <= P->t3max + IK_EPS) & v4_inside(q2, -P->t3max, 0.0) &
               v4_inside(q2, P->lim[4], P->lim[5]);
      if (!v4_any(ok)) continue;
      v4d s3 = j ? s3abs : -s3abs;
      v4d k2 = P->a2 * s3;
      v4d t2 = v4_atan2(k1 * B - k2 * A, k1 * A + k2 * B);
      v4d q1 = t2 * IK_DEG - P->off[1];
      v4d q3 = v4_wrap((P->phi - t2 - t3) * IK_DEG) - P->off[3];
      ok &= v4_inside(q3, P->lim[6], P->lim[7]);
      ok &= v4_inside(q1, 0.0, 180.0) & v4_inside(q1, P->lim[2], P->lim[3]);
      v4d dw = v4_wrap(q0 - ref0);
      v4d d = dw * dw + (q1 - ref1) * (q1 - ref1) + (q2 - ref2) * (q2 - ref2) + (q3 - ref3) * (q3 - ref3);
      v4m take = ok & (d < best);
      best = SEL(take, d, best);
      b0 = SEL(take, q0, b0);
      b1 = SEL(take, q1, b1);
      b2 = SEL(take, q2, b2);
      b3 = SEL(take, q3, b3);
    }
  }
  v4m found = (best < 1e300) & ~special;
  *q0o = b0, *q1o = b1, *q2o = b2, *q3o = b3;
  if (!v4_any(found)) return found;
  v4d zero = V4(0.0);
  v4d f0 = SEL(found, b0, zero), f1 = SEL(found, b1, zero), f2 = SEL(found, b2, zero),
      f3 = SEL(found, b3, zero);
  /* step 2 on the nearest candidate: FK (eq. 1) of its reported angles */
  v4d r1 = f0 * IK_RAD + P->off_rad[0];
  v4d r2 = f1 * IK_RAD + P->off_rad[1];
  v4d r23 = r2 + (f2 * IK_RAD + P->off_rad[2]);
  v4d r234 = r23 + (f3 * IK_RAD + P->off_rad[3]);
  v4d s1, c1, s2, c2, s23, c23, s234, c234;
  v4_sincos(r1, &s1, &c1);
  v4_sincos(r2, &s2, &c2);
  v4_sincos(r23, &s23, &c23);
  v4_sincos(r234, &s234, &c234);
  v4d reachv = P->a3 * c234 + P->a2 * c23 + P->a1 * c2;
  v4d ex = c1 * reachv - px, ey = s1 * reachv - py;
  v4d ez = P->a3 * s234 + P->a2 * s23 + P->a1 * s2 + P->d1 - pz;
  v4d e2 = ex * ex + ey * ey + ez * ez;
  return found & (e2 <= P->fktol * P->fktol);
}

#endif
