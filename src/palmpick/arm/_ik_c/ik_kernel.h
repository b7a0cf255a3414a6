/* The closed-form IK of eqs. (6)-(19) with the four-step choice of 2.5, one target at a time, written
 * without branches so that the compiler can run four targets per AVX2 instruction (ik_lane4.h is the same
 * operations on four lanes; ik.c runs them).
 *
 * No trig call: every output angle is one atan2 of an algebraic pair (the waist atan2(py, px) of eq. 6;
 * theta3 = atan2(|s3|, c3) of eqs. 11-13 for both elbows; theta2 = atan2(k1 B - k2 A, k1 A + k2 B) of eqs.
 * 14-16; theta4 = phi - theta2 - theta3), so a target costs 3 atan2 where one waist angle and one elbow pass
 * steps 1 and 3 (at most 7), each with one division. Step 2 (eq. 1's FK) needs no sin or cos either: each
 * joint's cosine and sine are its pair divided by the pair's length, which the closed form already has:
 * (px, py) / r for the waist (its sign per waist angle), (c3, s3) itself, and theta2's pair over A^2 + B^2,
 * since (k1 A + k2 B)^2 + (k1 B - k2 A)^2 = (k1^2 + k2^2)(A^2 + B^2) and k1^2 + k2^2 = A^2 + B^2 by eq. 11;
 * theta2 + theta3 + theta4 is the pitch phi. The check so evaluates eq. (1) for the candidate's own branch
 * (its waist sign, elbow sign and theta2 pair); that each reported angle is its pair's angle is the atan2's
 * accuracy (2 ulp against libm, tests/test_ik_kernel.py). Every helper is correct to ~1 ulp where the kernel
 * uses it (tests/test_ik_kernel.py and tests/test_arm_kinematics.py compare the kernel with libm and with
 * the detailed path joint by joint, and FK of its answers with the targets).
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
  double inv2a1a2, a1sq_a2sq, Bconst, a3c, zc;
  double wmid_c, wmid_s; /* the direction of the middle of the waist's range (ik_lane4's candidate) */
  int elbow_up;          /* theta3's range lies above 0 (ik_lane4's candidate) */
} ik_params;

#define IK_EPS 1e-9
#define IK_C3_ROUNDING 1e-12
#define IK_DEG (180.0 / 3.14159265358979323846)
#define IK_RAD (3.14159265358979323846 / 180.0)
/* a lane that the branch-free pass leaves to the exact pass (nothing survived, the snap, the z0 axis) */
#define IK_EXACT (-1)
/* a lane with more than one candidate, that the four-lane pass leaves to ik_lane (ik_lane4.h) */
#define IK_AGAIN (-2)

/* atan2 with one division, correct to ~1 ulp for finite arguments (NaN in, NaN out).
 * With a = min(|y|, |x|) and b = max(|y|, |x|), the octant's k pi/4 plus atan(t), t = a/b below tan(pi/8),
 * else (a - b)/(a + b): |t| <= tan(pi/8), inside fdlibm's atan polynomial's range |t| < 7/16 (its 11
 * coefficients, s_atan.c; evaluated by Estrin's scheme, which keeps the chain of dependent operations short:
 * the kernel's speed is set by that chain, not by the operation count). The octant's sign goes into t
 * before the division and k pi/4 (hi and lo parts) is known before the quotient is, so nothing but one add
 * follows the polynomial. */
#define IK_TAN_PI8 0.41421356237309503
#define IK_PIO4 7.85398163397448309616e-1
#define IK_PIO4_LO 3.061616997868382943065e-17 /* pi/4 - IK_PIO4 */
#define IK_ATAN_POLY(z, z2, z4, z8)                                            \
  (((3.33333333333329318027e-01 - 1.99999999998764832476e-01 * z) +            \
    z2 * (1.42857142725034663711e-01 - 1.11111104054623557880e-01 * z)) +      \
   z4 * ((9.09088713343650656196e-02 - 7.69187620504482999495e-02 * z) +       \
         z2 * (6.66107313738753120669e-02 - 5.83357013379057348645e-02 * z)) + \
   z8 * ((4.97687799461593236017e-02 - 3.65315727442169155270e-02 * z) + z2 * 1.62858201153657823623e-02))

IK_INLINE double ik_atan2(double y, double x) {
  double ay = fabs(y), ax = fabs(x);
  int swap = ay > ax, xneg = signbit(x) != 0;
  double mn = swap ? ax : ay, mx = swap ? ay : ax;
  int mid = mn > IK_TAN_PI8 * mx;
  double num = mid ? mn - mx : mn;
  num = (xneg ^ swap) ? -num : num;
  double den = mx == 0.0 ? 1.0 : (mid ? mn + mx : mx); /* atan2(0, 0) = 0 or pi as libm's */
  double k = mid ? 1.0 : 0.0;                          /* the octant: atan2 = k pi/4 + atan(t) */
  k = (swap ? -k : k) + (swap ? 2.0 : 0.0);
  k = xneg ? 4.0 - k : k;
  double chi = k * IK_PIO4, clo = (k * IK_PIO4 - chi) + k * IK_PIO4_LO;
  double t = num / den;
  double z = t * t, z2 = z * z, z4 = z2 * z2, z8 = z4 * z4;
  double r = chi + ((t + clo) - (t * z) * IK_ATAN_POLY(z, z2, z4, z8));
  return signbit(y) ? -r : r;
}

/* (-180, 180] as kinematics.wrap_deg: a - 360 n, exact (both subtractions are) for |a| < 2^43 */
IK_INLINE double ik_wrap(double a) {
  double w = a - 360.0 * nearbyint(a * (1.0 / 360.0));
  w = w > 180.0 ? w - 360.0 : w;
  return w <= -180.0 ? w + 360.0 : w;
}

/* the same for |a| < 540: the waist's angles (atan2 in degrees, plus 180 for the second) and theta4
 * (phi - theta2 - theta3 in degrees, with |phi| <= pi) */
IK_INLINE double ik_wrap_near(double a) {
  double w = a > 180.0 ? a - 360.0 : a;
  return w <= -180.0 ? w + 360.0 : w;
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

/* The fast pass for one target: 0 with the joints in q[0..3], or IK_EXACT.
 *
 * Every branch gets steps 1 (interference), 3 (rationality) and 2 (FK of eq. 1, from the cos/sin pairs
 * above); the nearest survivor (step 4) is the answer, as in the detailed path, since a survivor passes all
 * three steps whatever their order. A target where nothing survives (its reason must be told in the paper's
 * order), the waist snap of eq. 6 and the z0 axis are left to ik_exact. A branch whose waist angle (eq. 6)
 * or elbow (eq. 13) already fails step 3 is rejected before its theta2 is computed: the atan2 it would cost
 * decides nothing.
 */
IK_INLINE int ik_lane(double px, double py, double pz, double ref0, double ref1, double ref2, double ref3,
                      const ik_params* P, double* q) {
  if (((fabs(px) < 1e-15) & (fabs(py) < 1e-15)) |
      ((P->snap > 0.5) & ((px == 0.0) | (fabs(py) >= P->tpi * fabs(px)))))
    return IK_EXACT;
  double r = sqrt(px * px + py * py);
  double base = ik_atan2(py, px) * IK_DEG; /* eq. (6) */
  double B = P->Bconst + pz;               /* pz - d1 - a3 sin(phi) */
  double best = 1e300, b0 = NAN, b1 = NAN, b2 = NAN, b3 = NAN, tol2 = P->fktol * P->fktol;
  for (int k = 0; k < 2; ++k) {
    double q0 = ik_wrap_near(k ? base + 180.0 : base) - P->off[0];
    if (!(ik_inside(q0, P->wlo, P->whi) & ik_inside(q0, P->lim[0], P->lim[1]))) continue; /* (3) waist */
    double A = (k ? -r : r) - P->a3c; /* eq. (7): px c1 + py s1 = +-r */
    double rho2 = A * A + B * B;
    double c3 = (rho2 - P->a1sq_a2sq) * P->inv2a1a2;                               /* eq. (11) */
    if (!((c3 >= -1.0 - IK_C3_ROUNDING) & (c3 <= 1.0 + IK_C3_ROUNDING))) continue; /* out of reach */
    double rho_inv = 1.0 / rho2;
    c3 = c3 > 1.0 ? 1.0 : (c3 < -1.0 ? -1.0 : c3);
    double one_c = 1.0 - c3 * c3;
    double s3abs = sqrt(one_c > 0.0 ? one_c : 0.0); /* eq. (12) */
    double t3abs = ik_atan2(s3abs, c3);
    double k1 = P->a2 * c3 + P->a1;
    double dw = ik_wrap(q0 - ref0);
    for (int j = 0; j < 2; ++j) {
      double t3 = j ? t3abs : -t3abs;
      double q2 = t3 * IK_DEG - P->off[2];
      /* (1) the elbow's interference and (3) its range, before theta2 is known */
      if (!((fabs(q2) <= P->t3max + IK_EPS) & ik_inside(q2, -P->t3max, 0.0) &
            ik_inside(q2, P->lim[4], P->lim[5])))
        continue;
      double s3 = j ? s3abs : -s3abs;
      double k2 = P->a2 * s3;
      double Y = k1 * B - k2 * A, X = k1 * A + k2 * B;
      double t2 = ik_atan2(Y, X); /* eqs. (15)-(16), corrected */
      double q1 = t2 * IK_DEG - P->off[1];
      double q3 = ik_wrap_near((P->phi - t2 - t3) * IK_DEG) - P->off[3]; /* |phi| <= pi (Solver) */
      int ok = ik_inside(q3, P->lim[6], P->lim[7]) & ik_inside(q1, 0.0, 180.0) &
               ik_inside(q1, P->lim[2], P->lim[3]); /* (1) the wrist, (3) theta2 */
      /* (2) eq. (1) with this candidate's pairs: x, y = (c1, s1) (a3 c234 + a2 c23 + a1 c2), the waist's
         (c1, s1) = +-(px, py) / r, so the horizontal error is |+-reach - r|; c234, s234 = cos, sin phi */
      double c2 = X * rho_inv, s2 = Y * rho_inv;
      double c23 = c2 * c3 - s2 * s3, s23 = s2 * c3 + c2 * s3;
      double reach = P->a3c + P->a2 * c23 + P->a1 * c2;
      double eh = (k ? -reach : reach) - r, ez = P->zc + P->a2 * s23 + P->a1 * s2 - pz;
      ok &= eh * eh + ez * ez <= tol2;
      double d = dw * dw + (q1 - ref1) * (q1 - ref1) + (q2 - ref2) * (q2 - ref2) + (q3 - ref3) * (q3 - ref3);
      if (ok & (d < best)) { /* (4) */
        best = d;
        b0 = q0, b1 = q1, b2 = q2, b3 = q3;
      }
    }
  }
  if (!(best < 1e300)) return IK_EXACT;
  q[0] = b0, q[1] = b1, q[2] = b2, q[3] = b3;
  return 0;
}

#endif
