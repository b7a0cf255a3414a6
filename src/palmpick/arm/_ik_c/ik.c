/* palmpick.arm._ik: the compiled IK kernel (CPython C-API).
 *
 * Solver(params) holds one arm's parameters (selection.kernel_params builds the vector) and solves:
 *   solve(x, y, z, prev=None)  one target from plain floats: a 4-tuple of joints (deg) or a reason code
 *   batch(targets, prev, out, codes)  N targets (float64 (N, 3); prev (N, 4), (4,) or None), both cores
 *   floor(targets, out, codes)  the same traffic with no arithmetic: reads each target, writes its joints
 * The reason codes are selection.REASONS' indices. The math is in ik_kernel.h; this file is the exact
 * pass (libm, the paper's order of steps 1, 2, 3 for the reason) and the threads.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "ik_kernel.h"
#include "ik_lane4.h"

/* ---- the exact pass: every branch with steps 1, 2, 3 in the paper's order (selection.solve) ---- */

static double wrap_exact(double a) {
  double w = fmod(a + 180.0, 360.0);
  if (w < 0) w += 360.0;
  w -= 180.0;
  return w == -180.0 ? 180.0 : w;
}

static double fk_err2_exact(double q0, double q1, double q2, double q3, double px, double py, double pz,
                            const ik_params* P) {
  double r1 = (q0 + P->off[0]) * IK_RAD, r2 = (q1 + P->off[1]) * IK_RAD;
  double r23 = r2 + (q2 + P->off[2]) * IK_RAD, r234 = r23 + (q3 + P->off[3]) * IK_RAD;
  double reach = P->a3 * cos(r234) + P->a2 * cos(r23) + P->a1 * cos(r2);
  double ex = cos(r1) * reach - px, ey = sin(r1) * reach - py;
  double ez = P->a3 * sin(r234) + P->a2 * sin(r23) + P->a1 * sin(r2) + P->d1 - pz;
  return ex * ex + ey * ey + ez * ez;
}

static int ik_exact(double px, double py, double pz, const double* ref, int has_prev, const ik_params* P,
                    double* out) {
  double base;
  if (fabs(px) < 1e-15 && fabs(py) < 1e-15) {
    base = has_prev ? ref[0] : P->fallback; /* the free waist on the z0 axis */
  } else if (P->snap > 0.5 && (px == 0.0 || fabs(py / px) >= P->tpi)) {
    double r = px != 0.0 ? py / px : py; /* eq. (6) as printed */
    base = r >= 0.0 ? 90.0 : -90.0;
  } else {
    base = atan2(py, px) * IK_DEG;
  }
  double B = pz - P->d1 - P->a3 * P->sphi, best = 1e300, tol2 = P->fktol * P->fktol;
  int worst = 1;
  out[0] = out[1] = out[2] = out[3] = NAN;
  for (int k = 0; k < 2; ++k) {
    double theta1 = base + 180.0 * k, t1 = theta1 * IK_RAD;
    double A = px * cos(t1) + py * sin(t1) - P->a3 * P->cphi;
    double c3 = (A * A + B * B - P->a1 * P->a1 - P->a2 * P->a2) / (2.0 * P->a1 * P->a2);
    if (c3 < -1.0 - IK_C3_ROUNDING || c3 > 1.0 + IK_C3_ROUNDING) continue; /* out_of_reach */
    c3 = fmin(1.0, fmax(-1.0, c3));
    double s3abs = sqrt(fmax(0.0, 1.0 - c3 * c3));
    for (int j = 0; j < 2; ++j) {
      double s3 = j ? s3abs : -s3abs, k1 = P->a2 * c3 + P->a1, k2 = P->a2 * s3;
      double t2 = atan2(k1 * B - k2 * A, k1 * A + k2 * B), t3 = atan2(s3, c3);
      double q0 = wrap_exact(theta1) - P->off[0], q1 = t2 * IK_DEG - P->off[1];
      double q2 = t3 * IK_DEG - P->off[2], q3 = wrap_exact((P->phi - t2 - t3) * IK_DEG) - P->off[3];
      if (fabs(q2) > P->t3max + IK_EPS || !ik_inside(q3, P->lim[6], P->lim[7])) { /* (1) */
        worst = worst > 2 ? worst : 2;
        continue;
      }
      if (fk_err2_exact(q0, q1, q2, q3, px, py, pz, P) > tol2) { /* (2) */
        worst = worst > 3 ? worst : 3;
        continue;
      }
      int code = ik_rationality(q0, q1, q2, P); /* (3) */
      if (code) {
        worst = worst > code ? worst : code;
        continue;
      }
      double dw = wrap_exact(q0 - ref[0]); /* (4) */
      double d = dw * dw + (q1 - ref[1]) * (q1 - ref[1]) + (q2 - ref[2]) * (q2 - ref[2]) +
                 (q3 - ref[3]) * (q3 - ref[3]);
      if (d < best) {
        best = d;
        out[0] = q0, out[1] = q1, out[2] = q2, out[3] = q3;
      }
    }
  }
  return best < 1e300 ? 0 : worst;
}

/* ---- the batch: the branch-free pass four targets at a time (vectorised), then the exact pass where it
 * said so ---- */

typedef struct {
  const double *t, *prev;
  Py_ssize_t prev_stride; /* 4, or 0 for one state for all */
  int has_prev;
  double* out;
  int8_t* codes;
  Py_ssize_t lo, hi;
  const ik_params* P;
} chunk;

#if defined(__clang__)
#define SHUF(a, b, i, j, k, l) __builtin_shufflevector(a, b, i, j, k, l)
#else
#define SHUF(a, b, i, j, k, l) __builtin_shuffle(a, b, ((v4m){i, j, k, l}))
#endif

/* rows (a0..a3 of a, ...) into columns, in registers: the (N, 4) joints and references */
#define TRANSPOSE4(a, b, c, d)                                              \
  do {                                                                      \
    v4d lo_ab = SHUF(a, b, 0, 4, 2, 6), hi_ab = SHUF(a, b, 1, 5, 3, 7);     \
    v4d lo_cd = SHUF(c, d, 0, 4, 2, 6), hi_cd = SHUF(c, d, 1, 5, 3, 7);     \
    a = SHUF(lo_ab, lo_cd, 0, 1, 4, 5), b = SHUF(hi_ab, hi_cd, 0, 1, 4, 5); \
    c = SHUF(lo_ab, lo_cd, 2, 3, 6, 7), d = SHUF(hi_ab, hi_cd, 2, 3, 6, 7); \
  } while (0)

/* The branch-free pass over n targets (a multiple of 4) straight from the (N, 3) targets and (N, 4) or (4,)
 * references to the (N, 4) joints and the codes (0, or IK_EXACT for the exact pass): ik_lane4 on four
 * at a time, the rows turned into lanes and back by shuffles. One body compiled twice, for AVX2+FMA (one
 * ymm register per vector) and for plain x86-64 (two xmm), chosen by the CPU's features at the first call
 * (by feature, not model: an EPYC is no "haswell" to gcc). */
#define BLOCK_LANES_BODY                                                                               \
  v4d f0 = V4(ref[0]), f1 = V4(ref[1]), f2 = V4(ref[2]), f3 = V4(ref[3]);                              \
  for (Py_ssize_t i = 0; i < n; i += 4) {                                                              \
    v4d a, b, c, px, py, pz, q0, q1, q2, q3;                                                           \
    memcpy(&a, t + 3 * i, 32), memcpy(&b, t + 3 * i + 4, 32), memcpy(&c, t + 3 * i + 8, 32);           \
    px = SHUF(SHUF(a, b, 0, 3, 6, 7), c, 0, 1, 2, 5); /* x0 y0 z0 x1 | y1 z1 x2 y2 | z2 x3 y3 z3 */    \
    py = SHUF(SHUF(a, b, 1, 4, 7, 0), c, 0, 1, 2, 6);                                                  \
    pz = SHUF(SHUF(a, b, 2, 5, 0, 0), c, 0, 1, 4, 7);                                                  \
    if (ref_stride) {                                                                                  \
      const double* rp = ref + 4 * i;                                                                  \
      memcpy(&f0, rp, 32), memcpy(&f1, rp + 4, 32), memcpy(&f2, rp + 8, 32), memcpy(&f3, rp + 12, 32); \
      TRANSPOSE4(f0, f1, f2, f3);                                                                      \
    }                                                                                                  \
    v4m again, done = ik_lane4(px, py, pz, f0, f1, f2, f3, P, &q0, &q1, &q2, &q3, &again);             \
    TRANSPOSE4(q0, q1, q2, q3);                                                                        \
    double* o = out + 4 * i;                                                                           \
    memcpy(o, &q0, 32), memcpy(o + 4, &q1, 32), memcpy(o + 8, &q2, 32), memcpy(o + 12, &q3, 32);       \
    for (int k = 0; k < 4; ++k) codes[i + k] = (int8_t)((again[k] - 1) & ~done[k]); /* 0, -1, -2 */    \
  }

#define BLOCK_LANES_ARGS                                                                      \
  const double *restrict t, const double *restrict ref, int ref_stride, double *restrict out, \
      int8_t *restrict codes, Py_ssize_t n, const ik_params *restrict P

static void block_lanes_generic(BLOCK_LANES_ARGS) {
  BLOCK_LANES_BODY
}

#if defined(__GNUC__) && defined(__x86_64__)
__attribute__((target("avx2,fma"))) static void block_lanes_avx2(BLOCK_LANES_ARGS) {
  BLOCK_LANES_BODY
}

static int use_avx2(void) {
  static int known = -1;
  if (known < 0) {
    __builtin_cpu_init();
    /* PALMPICK_IK_NO_AVX2=1 runs the plain x86-64 build (tests compare it with the AVX2 one) */
    const char* off = getenv("PALMPICK_IK_NO_AVX2");
    known =
        !(off && off[0] && off[0] != '0') && __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  }
  return known;
}
#define block_lanes (use_avx2() ? block_lanes_avx2 : block_lanes_generic)
#else
#define block_lanes block_lanes_generic
#endif

static void chunk_lanes(const chunk* c) {
  const ik_params P = *c->P;
  const double* ref = c->has_prev ? c->prev : P.zero;
  int stride = c->has_prev && c->prev_stride;
  Py_ssize_t lo = c->lo, n4 = (c->hi - lo) & ~(Py_ssize_t)3, rest = c->hi - lo - n4;
  block_lanes(c->t + 3 * lo, stride ? ref + 4 * lo : ref, stride, c->out + 4 * lo, c->codes + lo, n4, &P);
  if (rest) { /* the last targets in a vector of four: copies of the first of them in the spare lanes */
    double t[12], r[16], o[16];
    int8_t codes[4];
    Py_ssize_t first = lo + n4;
    for (int k = 0; k < 4; ++k) {
      Py_ssize_t i = first + (k < rest ? k : 0);
      memcpy(t + 3 * k, c->t + 3 * i, 24);
      if (stride) memcpy(r + 4 * k, ref + 4 * i, 32);
    }
    block_lanes(t, stride ? r : ref, stride, o, codes, 4, &P);
    memcpy(c->out + 4 * first, o, (size_t)rest * 32);
    memcpy(c->codes + first, codes, (size_t)rest);
  }
}

static void* run_chunk(void* arg) {
  const chunk* c = arg;
  chunk_lanes(c);
  /* a non-finite target or reference passes neither ik_lane4 nor ik_lane (their comparisons are false):
     only the targets the four-lane pass left need looking at; ik_lane takes those with more than one
     candidate, ik_exact what is left */
  for (Py_ssize_t i = c->lo; i < c->hi; ++i) {
    int code = c->codes[i];
    if (code == 0) continue;
    double px = c->t[3 * i], py = c->t[3 * i + 1], pz = c->t[3 * i + 2];
    const double* ref = c->has_prev ? c->prev + c->prev_stride * i : c->P->zero;
    double* out = c->out + 4 * i;
    int finite_ref = isfinite(ref[0]) && isfinite(ref[1]) && isfinite(ref[2]) && isfinite(ref[3]);
    if (!(isfinite(px) && isfinite(py) && isfinite(pz) && finite_ref)) {
      out[0] = out[1] = out[2] = out[3] = NAN;
      c->codes[i] = 8; /* bad_input */
      continue;
    }
    if (code == IK_AGAIN) code = ik_lane(px, py, pz, ref[0], ref[1], ref[2], ref[3], c->P, out);
    c->codes[i] = (int8_t)(code ? ik_exact(px, py, pz, ref, c->has_prev, c->P, out) : 0);
  }
  return NULL;
}

static void* run_floor(void* arg) {
  const chunk* c = arg;
  for (Py_ssize_t i = c->lo; i < c->hi; ++i) {
    c->out[4 * i] = c->t[3 * i];
    c->out[4 * i + 1] = c->t[3 * i + 1];
    c->out[4 * i + 2] = c->t[3 * i + 2];
    c->out[4 * i + 3] = 0.0;
    c->codes[i] = 0;
  }
  return NULL;
}

#define MAX_THREADS 64
#define MIN_PER_THREAD 8192 /* below this a thread's start costs more than it saves */

static int n_threads(Py_ssize_t n) {
  long cpus = sysconf(_SC_NPROCESSORS_ONLN);
  if (cpus < 1) cpus = 1;
  if (cpus > MAX_THREADS) cpus = MAX_THREADS;
  Py_ssize_t by_size = n / MIN_PER_THREAD;
  if (by_size < 1) by_size = 1;
  return (int)(by_size < cpus ? by_size : cpus);
}

/* The threads take blocks of SHARE targets from one counter until none is left, rather than one fixed
 * share each: a thread that the machine delays (another process on its core) leaves its blocks to the
 * others instead of making every call wait for it. */
#define SHARE 4096

typedef struct {
  chunk base;
  Py_ssize_t n, next; /* next: the first target no thread has taken (atomic) */
  void* (*fn)(void*);
} shared_work;

static void* take_blocks(void* arg) {
  shared_work* w = arg;
  for (;;) {
    Py_ssize_t lo = __atomic_fetch_add(&w->next, SHARE, __ATOMIC_RELAXED);
    if (lo >= w->n) return NULL;
    chunk c = w->base;
    c.lo = lo, c.hi = lo + SHARE < w->n ? lo + SHARE : w->n;
    w->fn(&c);
  }
}

static void run_parallel(chunk base, Py_ssize_t n, int threads, void* (*fn)(void*)) {
  shared_work w = {base, n, 0, fn};
  pthread_t ids[MAX_THREADS];
  int started[MAX_THREADS] = {0};
  for (int k = 1; k < threads; ++k) started[k] = pthread_create(&ids[k], NULL, take_blocks, &w) == 0;
  take_blocks(&w); /* with no thread to be had, this one takes every block */
  for (int k = 1; k < threads; ++k)
    if (started[k]) pthread_join(ids[k], NULL);
}

/* ---- the Python type ---- */

typedef struct {
  PyObject_HEAD ik_params p;
} Solver;

#define N_PARAMS 28 /* selection.kernel_params' layout: _kernel.py's D1..ZERO */

static int Solver_init(Solver* self, PyObject* args, PyObject* kw) {
  PyObject* seq;
  if (!PyArg_ParseTuple(args, "O", &seq)) return -1;
  PyObject* fast = PySequence_Fast(seq, "Solver(params): a sequence of 28 numbers");
  if (!fast) return -1;
  if (PySequence_Fast_GET_SIZE(fast) != N_PARAMS) {
    Py_DECREF(fast);
    PyErr_Format(PyExc_ValueError, "Solver(params): %d numbers expected", N_PARAMS);
    return -1;
  }
  double v[N_PARAMS];
  for (int i = 0; i < N_PARAMS; ++i) {
    v[i] = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(fast, i));
    if (v[i] == -1.0 && PyErr_Occurred()) {
      Py_DECREF(fast);
      return -1;
    }
    if (!isfinite(v[i])) {
      Py_DECREF(fast);
      PyErr_Format(PyExc_ValueError, "Solver(params): parameter %d is not finite", i);
      return -1;
    }
  }
  Py_DECREF(fast);
  ik_params* P = &self->p;
  P->d1 = v[0], P->a1 = v[1], P->a2 = v[2], P->a3 = v[3];
  P->t3max = v[4], P->tpi = v[5], P->snap = v[6], P->wlo = v[7], P->whi = v[8];
  memcpy(P->lim, v + 9, sizeof P->lim);
  /* the pitch in [-pi, pi]: theta4 = phi - theta2 - theta3 then stays within ik_wrap_near's range */
  P->fktol = v[17], P->phi = remainder(v[18], 6.283185307179586), P->fallback = v[19];
  memcpy(P->off, v + 20, sizeof P->off);
  memcpy(P->zero, v + 24, sizeof P->zero);
  if (!(P->a1 > 0 && P->a2 > 0)) {
    PyErr_SetString(PyExc_ValueError, "Solver(params): a1 and a2 must be positive");
    return -1;
  }
  P->cphi = cos(P->phi), P->sphi = sin(P->phi);
  P->inv2a1a2 = 1.0 / (2.0 * P->a1 * P->a2);
  P->a1sq_a2sq = P->a1 * P->a1 + P->a2 * P->a2;
  P->Bconst = -P->d1 - P->a3 * P->sphi;
  P->a3c = P->a3 * P->cphi;
  P->zc = P->d1 + P->a3 * P->sphi;
  double wlo = fmax(P->wlo, P->lim[0]), whi = fmin(P->whi, P->lim[1]);
  double wmid = (0.5 * (wlo + whi) + P->off[0]) * IK_RAD;
  P->wmid_c = cos(wmid), P->wmid_s = sin(wmid);
  P->elbow_up = 0.5 * (fmax(-P->t3max, P->lim[4]) + fmin(0.0, P->lim[5])) + P->off[2] > 0.0;
  return 0;
}

static int read_prev(PyObject* obj, double* ref) {
  if (PyTuple_CheckExact(obj) && PyTuple_GET_SIZE(obj) == 4) {
    for (int i = 0; i < 4; ++i) {
      PyObject* item = PyTuple_GET_ITEM(obj, i);
      ref[i] = PyFloat_CheckExact(item) ? PyFloat_AS_DOUBLE(item) : PyFloat_AsDouble(item);
      if (ref[i] == -1.0 && PyErr_Occurred()) return -1;
    }
    return 0;
  }
  PyObject* fast = PySequence_Fast(obj, "prev: 4 joint angles (deg)");
  if (!fast) return -1;
  int ok = PySequence_Fast_GET_SIZE(fast) == 4;
  for (int i = 0; ok && i < 4; ++i) {
    ref[i] = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(fast, i));
    if (ref[i] == -1.0 && PyErr_Occurred()) ok = 0;
  }
  Py_DECREF(fast);
  if (!ok && !PyErr_Occurred()) PyErr_SetString(PyExc_ValueError, "prev: 4 joint angles (deg)");
  return ok ? 0 : -1;
}

/* solve(x, y, z, prev=None): (q0, q1, q2, q3) or the reason code */
static PyObject* Solver_solve(Solver* self, PyObject* const* args, Py_ssize_t nargs) {
  if (nargs < 3 || nargs > 4) {
    PyErr_SetString(PyExc_TypeError, "solve(x, y, z, prev=None)");
    return NULL;
  }
  double t[3], ref[4];
  for (int i = 0; i < 3; ++i) {
    t[i] = PyFloat_CheckExact(args[i]) ? PyFloat_AS_DOUBLE(args[i]) : PyFloat_AsDouble(args[i]);
    if (t[i] == -1.0 && PyErr_Occurred()) return NULL;
  }
  int has_prev = nargs == 4 && args[3] != Py_None;
  if (has_prev) {
    if (read_prev(args[3], ref) < 0) return NULL;
  } else {
    memcpy(ref, self->p.zero, sizeof ref);
  }
  if (!(isfinite(t[0]) && isfinite(t[1]) && isfinite(t[2])) ||
      !(isfinite(ref[0]) && isfinite(ref[1]) && isfinite(ref[2]) && isfinite(ref[3])))
    return PyLong_FromLong(8); /* bad_input */
  double q[4];
  int code = ik_lane(t[0], t[1], t[2], ref[0], ref[1], ref[2], ref[3], &self->p, q);
  if (code == IK_EXACT) code = ik_exact(t[0], t[1], t[2], ref, has_prev, &self->p, q);
  if (code) return PyLong_FromLong(code);
  PyObject* out = PyTuple_New(4);
  if (!out) return NULL;
  for (int i = 0; i < 4; ++i) {
    PyObject* f = PyFloat_FromDouble(q[i]);
    if (!f) {
      Py_DECREF(out);
      return NULL;
    }
    PyTuple_SET_ITEM(out, i, f);
  }
  return out;
}

static int get_buffer(PyObject* obj, Py_buffer* view, int writable, const char* fmt, Py_ssize_t n,
                      Py_ssize_t per, const char* what) {
  if (PyObject_GetBuffer(obj, view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0)) < 0)
    return -1;
  Py_ssize_t item = fmt[0] == 'd' ? 8 : 1;
  int fmt_ok = view->format && (strcmp(view->format, fmt) == 0 ||
                                (view->format[0] == '<' && strcmp(view->format + 1, fmt) == 0) ||
                                (view->format[0] == '=' && strcmp(view->format + 1, fmt) == 0));
  if (!fmt_ok || view->itemsize != item || (n >= 0 && view->len != n * per * item)) {
    PyErr_Format(PyExc_ValueError, "%s: a C-contiguous %s buffer of %zd x %zd expected", what,
                 fmt[0] == 'd' ? "float64" : "int8", n, per);
    PyBuffer_Release(view);
    return -1;
  }
  return 0;
}

static PyObject* batch_or_floor(Solver* self, PyObject* targets, PyObject* prev, PyObject* out,
                                PyObject* codes, int floor_only) {
  Py_buffer tv, pv = {0}, ov, cv;
  if (get_buffer(targets, &tv, 0, "d", -1, 3, "targets") < 0) return NULL;
  if (tv.len % 24) {
    PyBuffer_Release(&tv);
    PyErr_SetString(PyExc_ValueError, "targets: (N, 3) float64");
    return NULL;
  }
  Py_ssize_t n = tv.len / 24;
  int has_prev = prev != Py_None;
  Py_ssize_t stride = 4;
  if (has_prev) {
    if (PyObject_GetBuffer(prev, &pv, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) goto fail_t;
    int ok = pv.itemsize == 8 && pv.format && strchr(pv.format, 'd') && (pv.len == 32 || pv.len == n * 32);
    if (!ok) {
      PyErr_SetString(PyExc_ValueError, "prev: float64 (N, 4) or (4,)");
      PyBuffer_Release(&pv);
      goto fail_t;
    }
    stride = pv.len == 32 && n != 1 ? 0 : 4;
  }
  if (get_buffer(out, &ov, 1, "d", n, 4, "out") < 0) goto fail_p;
  if (get_buffer(codes, &cv, 1, "b", n, 1, "codes") < 0) goto fail_o;
  chunk base = {tv.buf, has_prev ? pv.buf : NULL, stride, has_prev, ov.buf, cv.buf, 0, n, &self->p};
  int threads = n_threads(n);
  Py_BEGIN_ALLOW_THREADS run_parallel(base, n, threads, floor_only ? run_floor : run_chunk);
  Py_END_ALLOW_THREADS PyBuffer_Release(&cv);
  PyBuffer_Release(&ov);
  if (has_prev) PyBuffer_Release(&pv);
  PyBuffer_Release(&tv);
  return PyLong_FromLong(threads);
fail_o:
  PyBuffer_Release(&ov);
fail_p:
  if (has_prev) PyBuffer_Release(&pv);
fail_t:
  PyBuffer_Release(&tv);
  return NULL;
}

static PyObject* Solver_batch(Solver* self, PyObject* const* args, Py_ssize_t nargs) {
  if (nargs != 4) {
    PyErr_SetString(PyExc_TypeError, "batch(targets, prev, out, codes)");
    return NULL;
  }
  return batch_or_floor(self, args[0], args[1], args[2], args[3], 0);
}

static PyObject* Solver_floor(Solver* self, PyObject* const* args, Py_ssize_t nargs) {
  if (nargs != 3) {
    PyErr_SetString(PyExc_TypeError, "floor(targets, out, codes)");
    return NULL;
  }
  return batch_or_floor(self, args[0], Py_None, args[1], args[2], 1);
}

static PyMethodDef Solver_methods[] = {
    {"solve", (PyCFunction)(void (*)(void))Solver_solve, METH_FASTCALL,
     "solve(x, y, z, prev=None): a 4-tuple of joints (deg), or the reason code (selection.REASONS)"},
    {"batch", (PyCFunction)(void (*)(void))Solver_batch, METH_FASTCALL,
     "batch(targets, prev, out, codes): N targets on every core; returns the number of threads used"},
    {"floor", (PyCFunction)(void (*)(void))Solver_floor, METH_FASTCALL,
     "floor(targets, out, codes): the batch's memory traffic and threads with no arithmetic"},
    {NULL, NULL, 0, NULL},
};

static PyTypeObject SolverType = {
    PyVarObject_HEAD_INIT(NULL, 0).tp_name = "palmpick.arm._ik.Solver",
    .tp_basicsize = sizeof(Solver),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "One arm's IK kernel: Solver(params) with selection.kernel_params' 28 numbers",
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)Solver_init,
    .tp_methods = Solver_methods,
};

/* the helpers themselves, for the tests that compare them with libm */
static PyObject* py_atan2(PyObject* m, PyObject* const* args, Py_ssize_t nargs) {
  if (nargs != 2) return PyErr_Format(PyExc_TypeError, "atan2(y, x)");
  return PyFloat_FromDouble(ik_atan2(PyFloat_AsDouble(args[0]), PyFloat_AsDouble(args[1])));
}

static PyObject* py_simd(PyObject* m, PyObject* unused) {
#if defined(__GNUC__) && defined(__x86_64__)
  return PyUnicode_FromString(use_avx2() ? "avx2+fma" : "x86-64");
#else
  return PyUnicode_FromString("generic");
#endif
}

static PyMethodDef module_methods[] = {
    {"simd", (PyCFunction)py_simd, METH_NOARGS, "the instruction set the batch runs on"},
    {"atan2", (PyCFunction)(void (*)(void))py_atan2, METH_FASTCALL, "the kernel's atan2"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_ik", "palmpick's compiled IK kernel", -1,
                                    module_methods};

PyMODINIT_FUNC PyInit__ik(void) {
#if defined(__GNUC__) && defined(__x86_64__)
  use_avx2(); /* decided here, once, before any thread of batch() asks */
#endif
  if (PyType_Ready(&SolverType) < 0) return NULL;
  PyObject* m = PyModule_Create(&module);
  if (!m) return NULL;
  Py_INCREF(&SolverType);
  if (PyModule_AddObject(m, "Solver", (PyObject*)&SolverType) < 0) {
    Py_DECREF(&SolverType);
    Py_DECREF(m);
    return NULL;
  }
  return m;
}
