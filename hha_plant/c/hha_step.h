/* One communication step of the HHA plant in C: the twin of hha_plant/integrator.py.
 *
 * hha_step() advances the state x = (q1, q2, q3 m, dq1, dq2, dq3 m/s) by h seconds under
 * a thrust tau (N) held over the step, with `substeps` classical RK4 steps and eq. (20)'s
 * Coulomb term as Filippov stick-slip friction, exactly as rk4_step() does: the same
 * floating-point operations in the same order, so the two agree to the last bit on the
 * same platform (tests/test_native_core.py holds them together). */
#ifndef HHA_STEP_H
#define HHA_STEP_H

#include <stddef.h>

#include "hha_dynamics.h"

/* The plant's parameters as the step uses them (ArmParams). */
typedef struct {
    double c[HHA_N_COEFF]; /* ArmParams.coefficients, in COEFF_NAMES order */
    double gain;           /* ArmParams.disturbance_gain, 1 */
    double lo[3], hi[3];   /* stroke ranges of q1..q3, m */
    double k[HHA_N_CONST]; /* hha_dynamics_constants(c), filled by hha_plant_set */
} hha_plant;

/* Fill *p from the coefficients c (HHA_N_COEFF), gain and strokes lo/hi (3 each, m). */
void hha_plant_set(hha_plant *p, const double *c, double gain, const double *lo,
                   const double *hi);

/* sizeof(hha_plant), for callers that hold it as opaque memory (ctypes). */
size_t hha_plant_size(void);

/* dynamics_terms (hha_dynamics.h) at one state x, as a step may be handed them. */
typedef struct {
    int valid;    /* 1: t holds the terms at x, computed without a floating-point exception */
    double x[6];  /* the state: q m, dq m/s */
    double t[12]; /* M(q) entries, C(q, dq) dq, G(q) */
} hha_terms;

/* Why a step failed (codes returned by hha_step). */
enum {
    HHA_STEP_OK = 0,
    HHA_STEP_BAD_ARGUMENT = 1, /* h not finite or <= 0, substeps < 1, tau not finite */
    HHA_STEP_NOT_FINITE = 2,   /* PlantDivergenceError: the state became NaN or inf */
    HHA_STEP_LEFT_STROKE = 3,  /* StrokeRangeError: a tube left its stroke */
    HHA_STEP_NOT_ASSEMBLED = 4 /* StrokeRangeError: the linkage could not be assembled */
};

typedef struct {
    int joint;   /* 0-based joint that left its stroke (HHA_STEP_LEFT_STROKE) */
    double t;    /* time of the failing substep's end (start for NOT_ASSEMBLED), s */
    double x[6]; /* the state then */
} hha_failure;

/* Advance x from time t (s) by h (s). On success x holds the new state, d (if not NULL)
 * the eq. (20) force D at it (N) and HHA_STEP_OK is returned; on failure x and d are
 * unchanged, *why (if not NULL) says where, and the code is returned. */
int hha_step(const hha_plant *p, double t, double h, int substeps, const double tau[3],
             double x[6], double d[3], hha_failure *why);

/* hha_step with, in *seed (NULL allowed, or not valid), the dynamics terms of the plant *p
 * (the same coefficients) at some state, e.g. the controller's nominal model's at the
 * step's start: an evaluation there is copied, not made again (the same doubles). */
int hha_step_seeded(const hha_plant *p, double t, double h, int substeps, const double tau[3],
                    double x[6], double d[3], hha_failure *why, const hha_terms *seed);

/* eq. (20): gain * (a + b dq + c sin(q) + e sgn(dq)) per joint, N (disturbance()). */
void hha_disturbance(double gain, const double x[6], double d[3]);

/* Return codes of hha_inverse_dynamics. */
enum {
    HHA_ID_OK = 0,
    HHA_ID_LEFT_STROKE = 1,  /* a q outside its stroke, or NaN (check_in_stroke raises) */
    HHA_ID_FP_EXCEPTION = 2  /* invalid operation, division by zero or overflow on the way */
};

/* The nominal inverse dynamics tau = M(q) a + C(q, dq) dq + G(q) (N), without eq. (20):
 * the thrust of dynamics.inverse_dynamics_of(p), the same doubles. in = (q1..q3 m,
 * dq1..dq3 m/s, a1..a3 m/s^2). tau is written only when HHA_ID_OK is returned; on any
 * other code the caller lets the Python twin decide (it raises, or returns what Python's
 * arithmetic gives where C only flagged an exception). The caller's floating-point
 * exception flags are left as they were. */
int hha_inverse_dynamics(const hha_plant *p, const double in[9], double tau[3]);

/* hha_inverse_dynamics that also gives, when terms is not NULL, the dynamics terms it
 * evaluated at (q, dq): valid when HHA_ID_OK is returned (no exception was flagged). */
int hha_inverse_dynamics_terms(const hha_plant *p, const double in[9], double tau[3],
                               hha_terms *terms);

#endif
