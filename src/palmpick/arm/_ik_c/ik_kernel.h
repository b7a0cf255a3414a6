/* The closed-form IK of eqs. (6)-(19) with the four-step choice of 2.5, one target at a time, written
 * without branches so that the compiler can run four targets per AVX2 instruction (see ik.c).
 *
 * Trig: the waist's cos/sin are px/r, py/r (no call); every output angle is one atan2 of an algebraic pair
 * (eqs. 11-16: theta3 = atan2(|s3|, c3) for both elbows, theta2 = atan2(k1 B - k2 A, k1 A + k2 B)), so a
 * target costs at most 7 atan2 (3 where one waist branch and one elbow are rational), each with two divisions
 * and no libm call. The FK check (eq. 1) evaluates sin/cos
 * of the reported angles themselves. Every helper here is correct to ~1 ulp in the range the kernel uses
 * (tests/test_arm_kinematics.py compares the kernel with the detailed path joint by joint).
 */
#ifndef PALMPICK_IK_KERNEL_H
#define PALMPICK_IK_KERNEL_H

#include <math.h>
#include <stdint.h>

#if defined(__GNUC__)
#define IK_INLINE static inline __attribute__((always_inline))
#else
#define IK_INLINE static inline
#endif

typedef struct {
  double d1, a1, a2, a3;
  double t3max, tpi, snap;
  double wlo, whi;
  double lim[8]; /* lo, hi per joint (deg) */
  double fktol;  /* m */
  double phi, cphi, sphi;
  double fallback; /* waist on the z0 axis with no previous state (deg) */
  double off[4];   /* D-H theta offsets (deg) */
  double zero[4];  /* zero pose (deg): the smoothness reference with no previous state */
  /* derived */
  double inv2a1a2, a1sq_a2sq, Bconst, off_rad[4];
} ik_params;

#define IK_EPS 1e-9
#define IK_C3_ROUNDING 1e-12
#define IK_DEG (180.0 / 3.14159265358979323846)
#define IK_RAD (3.14159265358979323846 / 180.0)
/* a lane that the branch-free pass leaves to the exact pass (nothing survived, the snap, the z0 axis) */
#define IK_EXACT (-1)

IK_INLINE double ik_sel(int c, double a, double b) {
  return c ? a : b;
}

/* atan2 by Cephes' atan (range |u| <= 0.66 with a 4/5 rational, Moshier), folded into one division for the
 * argument: a = min(|y|,|x|), b = max; u = a/b, or (a-b)/(a+b) above tan(33.4 deg) (then atan = pi/4 + ...).
 */
IK_INLINE double ik_atan2(double y, double x) {
  const double PIO2 = 1.57079632679489661923, PIO4 = 7.85398163397448309616e-1;
  const double MOREBITS = 6.123233995736765886130e-17;
  const double PI = 3.14159265358979323846;
  double ay = fabs(y), ax = fabs(x);
  int swap = ay > ax;
  double mn = swap ? ax : ay, mx = swap ? ay : ax;
  int mid = mn > 0.66 * mx;
  double num = mid ? mn - mx : mn;
  double den = mid ? mn + mx : mx;
  den = den == 0.0 ? 1.0 : den; /* atan2(0, 0) = 0 as libm's */
  double u = num / den;
  double z = u * u;
  double p =
      (((-8.750608600031904122785e-01 * z - 1.615753718733365076637e+01) * z - 7.500855792314704667340e+01) *
           z -
       1.228866684490136173410e+02) *
          z -
      6.485021904942025371773e+01;
  double q = ((((z + 2.485846490142306297962e+01) * z + 1.650270098316988542046e+02) * z +
               4.328810604912902668951e+02) *
                  z +
              4.853903996359136964868e+02) *
                 z +
             1.945506571482613964425e+02;
  double r = u + u * (z * p / q);
  r = mid ? (PIO4 + r) + 0.5 * MOREBITS : r;
  r = swap ? (PIO2 - r) + MOREBITS : r;
  r = (copysign(1.0, x) < 0.0) ? (PI - r) + 2.0 * MOREBITS : r;
  return copysign(r, y);
}

/* sin and cos of |x| < 32 pi: Cody-Waite reduction by pi/2 (three parts of pi/2, Cephes' DP1-3 halved) and
 * Cephes' sin/cos polynomials on [-pi/4, pi/4]. */
IK_INLINE void ik_sincos(double x, double* s, double* c) {
  const double TWO_OVER_PI = 6.36619772367581343076e-1;
  const double P1 = 7.85398125648498535156e-1 * 2, P2 = 3.77489470793079817668e-8 * 2,
               P3 = 2.69515142907905952645e-15 * 2;
  double k = nearbyint(x * TWO_OVER_PI);
  double r = ((x - k * P1) - k * P2) - k * P3;
  double z = r * r;
  double sp =
      ((((((1.58962301576546568060e-10 * z - 2.50507477628578072866e-8) * z + 2.75573136213857245213e-6) * z -
          1.98412698295895385996e-4) *
             z +
         8.33333333332211858878e-3) *
            z -
        1.66666666666666307295e-1));
  double sr = r + r * z * sp;
  double cp =
      (((((-1.13585365213876817300e-11 * z + 2.08757008419747316778e-9) * z - 2.75573141792967388112e-7) * z +
         2.48015872888517045348e-5) *
            z -
        1.38888888888730564116e-3) *
           z +
       4.16666666666665929218e-2);
  double cr = 1.0 - 0.5 * z + z * z * cp;
  double q = k - 4.0 * floor(k * 0.25); /* the quadrant 0..3, kept in double: AVX2 has no double -> int64 */
  int odd = (q == 1.0) | (q == 3.0);
  double ss = odd ? cr : sr;
  double cc = odd ? sr : cr;
  *s = q >= 2.0 ? -ss : ss;
  *c = ((q == 1.0) | (q == 2.0)) ? -cc : cc;
}

/* (-180, 180] as kinematics.wrap_deg */
IK_INLINE double ik_wrap(double a) {
  double w = a - 360.0 * floor((a + 180.0) * (1.0 / 360.0));
  w = w >= 180.0 ? w - 360.0 : w; /* (a + 180) / 360 rounded up to an integer */
  w = w < -180.0 ? w + 360.0 : w;
  return w == -180.0 ? 180.0 : w;
}

IK_INLINE int ik_inside(double v, double lo, double hi) {
  return (lo - IK_EPS <= v) & (v <= hi + IK_EPS);
}

/* Step 3 (rationality): 0, or the reason code (4 theta2, 5 theta3, 6 waist) */
IK_INLINE int ik_rationality(double q0, double q1, double q2, const ik_params* P) {
  int ok1 = ik_inside(q1, 0.0, 180.0) & ik_inside(q1, P->lim[2], P->lim[3]);
  int ok2 = ik_inside(q2, -P->t3max, 0.0) & ik_inside(q2, P->lim[4], P->lim[5]);
  int ok0 = ik_inside(q0, P->wlo, P->whi) & ik_inside(q0, P->lim[0], P->lim[1]);
  return !ok1 ? 4 : (!ok2 ? 5 : (!ok0 ? 6 : 0));
}

/* Squared distance from eq. (1)'s FK of the joints (deg) to the target, sin/cos of the angles themselves. */
IK_INLINE double ik_fk_err2(double q0, double q1, double q2, double q3, double px, double py, double pz,
                            const ik_params* P) {
  double r1 = q0 * IK_RAD + P->off_rad[0];
  double r2 = q1 * IK_RAD + P->off_rad[1];
  double r23 = r2 + (q2 * IK_RAD + P->off_rad[2]);
  double r234 = r23 + (q3 * IK_RAD + P->off_rad[3]);
  double s1, c1, s2, c2, s23, c23, s234, c234;
  ik_sincos(r1, &s1, &c1);
  ik_sincos(r2, &s2, &c2);
  ik_sincos(r23, &s23, &c23);
  ik_sincos(r234, &s234, &c234);
  double reach = P->a3 * c234 + P->a2 * c23 + P->a1 * c2;
  double ex = c1 * reach - px, ey = s1 * reach - py;
  double ez = P->a3 * s234 + P->a2 * s23 + P->a1 * s2 + P->d1 - pz;
  return ex * ex + ey * ey + ez * ez;
}

/* The fast pass for one target: 0 with the joints in q[0..3], or IK_EXACT.
 *
 * All four branches get steps 1 (interference) and 3 (rationality); the nearest of those that pass
 * (step 4) then gets step 2, FK of its own reported angles. That is the detailed path's answer: a target
 * whose nearest interference-free rational candidate lands on it has that candidate as the nearest
 * survivor of all three steps, since every survivor is among those candidates. Every other target (its
 * candidate missed, or nothing passed, when the reasons must be told in the paper's order; the waist snap
 * of eq. 6 or the z0 axis) is left to ik_exact. A branch whose waist angle (eq. 6) or elbow (eq. 13)
 * already fails step 3 is rejected before its theta2 is computed: the atan2 it would cost decides nothing.
 */
IK_INLINE int ik_lane(double px, double py, double pz, double ref0, double ref1, double ref2, double ref3,
                      const ik_params* P, double* q) {
  if (((fabs(px) < 1e-15) & (fabs(py) < 1e-15)) |
      ((P->snap > 0.5) & ((px == 0.0) | (fabs(py) >= P->tpi * fabs(px)))))
    return IK_EXACT;
  double r = sqrt(px * px + py * py);
  double base = ik_atan2(py, px) * IK_DEG; /* eq. (6) */
  double B = P->Bconst + pz;               /* pz - d1 - a3 sin(phi) */
  double best = 1e300, b0 = NAN, b1 = NAN, b2 = NAN, b3 = NAN;
  for (int k = 0; k < 2; ++k) {
    double q0 = ik_wrap(base + 180.0 * k) - P->off[0];
    if (!(ik_inside(q0, P->wlo, P->whi) & ik_inside(q0, P->lim[0], P->lim[1]))) continue; /* (3) waist */
    double A = (k ? -r : r) - P->a3 * P->cphi;                /* eq. (7): px c1 + py s1 = +-r */
    double c3 = (A * A + B * B - P->a1sq_a2sq) * P->inv2a1a2; /* eq. (11) */
    if (!((c3 >= -1.0 - IK_C3_ROUNDING) & (c3 <= 1.0 + IK_C3_ROUNDING))) continue; /* out of reach */
    c3 = c3 > 1.0 ? 1.0 : (c3 < -1.0 ? -1.0 : c3);
    double s3abs = sqrt(fmax(0.0, 1.0 - c3 * c3)); /* eq. (12) */
    double t3abs = ik_atan2(s3abs, c3);
    double k1 = P->a2 * c3 + P->a1;
    for (int j = 0; j < 2; ++j) {
      double t3 = j ? t3abs : -t3abs;
      double q2 = t3 * IK_DEG - P->off[2];
      /* (1) the elbow's interference and (3) its range, before theta2 is known */
      if (!((fabs(q2) <= P->t3max + IK_EPS) & ik_inside(q2, -P->t3max, 0.0) &
            ik_inside(q2, P->lim[4], P->lim[5])))
        continue;
      double s3 = j ? s3abs : -s3abs;
      double k2 = P->a2 * s3;
      double t2 = ik_atan2(k1 * B - k2 * A, k1 * A + k2 * B); /* eqs. (15)-(16), corrected */
      double q1 = t2 * IK_DEG - P->off[1];
      double q3 = ik_wrap((P->phi - t2 - t3) * IK_DEG) - P->off[3];
      int ok = ik_inside(q3, P->lim[6], P->lim[7]) & (ik_rationality(q0, q1, q2, P) == 0);
      double dw = ik_wrap(q0 - ref0);
      double d = dw * dw + (q1 - ref1) * (q1 - ref1) + (q2 - ref2) * (q2 - ref2) + (q3 - ref3) * (q3 - ref3);
      if (ok & (d < best)) {
        best = d;
        b0 = q0, b1 = q1, b2 = q2, b3 = q3;
      }
    }
  }
  if (!(best < 1e300)) return IK_EXACT;
  if (!(ik_fk_err2(b0, b1, b2, b3, px, py, pz, P) <= P->fktol * P->fktol)) return IK_EXACT; /* (2) */
  q[0] = b0, q[1] = b1, q[2] = b2, q[3] = b3;
  return 0;
}

#endif
