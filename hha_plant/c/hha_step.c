/* One communication step of the HHA plant: the C twin of hha_plant/integrator.py (and of
 * the parts of hha_plant/dynamics.py it calls). Each function names the Python function
 * it mirrors; the arithmetic is written in the same order so that results are the same
 * doubles. Python raises on a math domain error (acos, sqrt) or a division by zero; here
 * those set the FE_INVALID / FE_DIVBYZERO flags, which hha_step() reads after each
 * substep. Build with -ffp-contract=off (no fused multiply-add), as fmu/native.py does. */
#include <fenv.h>
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "hha_step.h"

#define MAX_EVENTS_PER_SUBSTEP 8    /* integrator.MAX_EVENTS_PER_SUBSTEP */
#define EVENT_TIME_TOLERANCE 1e-12  /* integrator.EVENT_TIME_TOLERANCE */

/* dynamics.DISTURBANCE_COEFFICIENTS: (constant N, viscous N s/m, sin(q) N, Coulomb N). */
static const double DIST[3][4] = {{10.0, 20.0, 20.0, 5.0}, {10.0, 20.0, 20.0, 5.0},
                                  {8.0, 15.0, 15.0, 3.0}};
static const double REST_MODES[3] = {0.0, 1.0, -1.0}; /* integrator.REST_MODES */

typedef struct {
    double s[3]; /* Coulomb signs in {-1, 0, 1} */
    int k[3];    /* stuck flags */
} modes;

/* dynamics.sign */
static double sign_of(double x) { return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : 0.0); }

/* dynamics.solve_symmetric3 */
static void solve_symmetric3(const double *m, const double *b, double *x) {
    const double c11 = m[3] * m[5] - m[4] * m[4], c12 = m[2] * m[4] - m[1] * m[5];
    const double c13 = m[1] * m[4] - m[2] * m[3];
    const double det = m[0] * c11 + m[1] * c12 + m[2] * c13;
    const double c22 = m[0] * m[5] - m[2] * m[2], c23 = m[1] * m[2] - m[0] * m[4];
    const double c33 = m[0] * m[3] - m[1] * m[1];
    const double inv = 1.0 / det;
    x[0] = (c11 * b[0] + c12 * b[1] + c13 * b[2]) * inv;
    x[1] = (c12 * b[0] + c22 * b[1] + c23 * b[2]) * inv;
    x[2] = (c13 * b[0] + c23 * b[1] + c33 * b[2]) * inv;
}

/* dynamics._solve3 (Cramer's rule, general 3x3) */
static void solve3(double a[3][3], const double *b, double *x) {
    const double c11 = a[1][1] * a[2][2] - a[1][2] * a[2][1];
    const double c12 = a[1][2] * a[2][0] - a[1][0] * a[2][2];
    const double c13 = a[1][0] * a[2][1] - a[1][1] * a[2][0];
    const double inv = 1.0 / (a[0][0] * c11 + a[0][1] * c12 + a[0][2] * c13);
    x[0] = (b[0] * c11 + b[1] * (a[0][2] * a[2][1] - a[0][1] * a[2][2]) +
            b[2] * (a[0][1] * a[1][2] - a[0][2] * a[1][1])) * inv;
    x[1] = (b[0] * c12 + b[1] * (a[0][0] * a[2][2] - a[0][2] * a[2][0]) +
            b[2] * (a[0][2] * a[1][0] - a[0][0] * a[1][2])) * inv;
    x[2] = (b[0] * c13 + b[1] * (a[0][1] * a[2][0] - a[0][0] * a[2][1]) +
            b[2] * (a[0][0] * a[1][1] - a[0][1] * a[1][0])) * inv;
}

/* The dynamics terms at a state, remembered: an evaluation at a state already seen (the
 * same bits) with the same plant gives the same doubles, so it is copied instead of
 * computed again. Kept are the states a step returns to (the start of each RK4 step, the
 * points where the stick-slip search asks for the friction needed), never a state whose
 * evaluation raised FE_INVALID or FE_DIVBYZERO (hha_step reads those flags per substep). */
#define MEMO_SIZE 4

typedef struct {
    const hha_plant *p;
    hha_terms memo[MEMO_SIZE];
    int next; /* the entry the next store replaces */
} plant_run;

static void terms_at(plant_run *r, const double *x, int keep, double *t) {
    if (keep)
        for (int i = 0; i < MEMO_SIZE; i++)
            if (r->memo[i].valid && memcmp(r->memo[i].x, x, sizeof r->memo[i].x) == 0) {
                memcpy(t, r->memo[i].t, sizeof r->memo[i].t);
                return;
            }
    hha_dynamics_terms(x[0], x[1], x[2], x[3], x[4], x[5], r->p->c, r->p->k, t);
    if (!keep || fetestexcept(FE_INVALID | FE_DIVBYZERO)) return;
    hha_terms *e = &r->memo[r->next];
    r->next = (r->next + 1) % MEMO_SIZE;
    e->valid = 1;
    memcpy(e->x, x, sizeof e->x);
    memcpy(e->t, t, sizeof e->t);
}

/* dynamics.accel_signed: accelerations with the Coulomb signs s given (keep: see
 * terms_at). */
static void accel_signed(plant_run *r, const double *x, const double *tau, const double *s,
                         int keep, double *acc) {
    double t[12], b[3];
    terms_at(r, x, keep, t);
    const double k = r->p->gain;
    if (k != 0.0)
        for (int j = 0; j < 3; j++)
            t[6 + j] += k * (DIST[j][0] + DIST[j][1] * x[3 + j] + DIST[j][2] * sin(x[j]) +
                             DIST[j][3] * s[j]);
    for (int j = 0; j < 3; j++) b[j] = tau[j] - t[6 + j] - t[9 + j];
    solve_symmetric3(t, b, acc);
}

/* dynamics.accel_stuck: accelerations (out[0..2]) with the stuck tubes held at rest, and
 * the ratio s* of friction needed to Coulomb force of each stuck tube (out[3..5]). */
static void accel_stuck(plant_run *r, const double *x, const double *tau, const modes *m,
                        int keep, double *out) {
    double t[12], f[3], rhs[3], rows[3][3], acc[3];
    terms_at(r, x, keep, t);
    const double k = r->p->gain;
    const double full[3][3] = {{t[0], t[1], t[2]}, {t[1], t[3], t[4]}, {t[2], t[4], t[5]}};
    for (int j = 0; j < 3; j++)
        f[j] = tau[j] - t[6 + j] - t[9 + j] -
               k * (DIST[j][0] + DIST[j][1] * x[3 + j] + DIST[j][2] * sin(x[j]));
    for (int j = 0; j < 3; j++) {
        rhs[j] = f[j];
        for (int i = 0; i < 3; i++) rows[j][i] = m->k[j] ? (i == j ? 1.0 : 0.0) : full[j][i];
        if (m->k[j]) rhs[j] = 0.0;
        else rhs[j] -= k * DIST[j][3] * m->s[j];
    }
    solve3(rows, rhs, acc);
    for (int j = 0; j < 3; j++) {
        out[j] = acc[j];
        out[3 + j] = 0.0;
        if (!m->k[j]) continue;
        double applied = 0.0;
        for (int i = 0; i < 3; i++) applied += full[j][i] * acc[i];
        const double needed = f[j] - applied, coulomb = k * DIST[j][3];
        out[3 + j] = coulomb > 0 ? needed / coulomb : copysign(INFINITY, needed);
    }
}

static int any_stuck(const modes *m) { return m->k[0] || m->k[1] || m->k[2]; }

/* The stages of one RK4 step (integrator.RK4Stages): the velocities and accelerations
 * at its four evaluations, per joint. */
typedef struct {
    double v[3], w[3], xs[3], y[3]; /* velocities, m/s */
    double a[3], b[3], c[3], d[3];  /* accelerations, m/s^2 */
} rk4_stages;

/* integrator.rk4_frozen and rk4_with_stages: one RK4 step of length dt with the modes
 * held, and its stages in *st unless st is NULL (its first stage at x remembered: a step
 * to an event starts there). */
static void rk4_frozen(plant_run *r, const double *x, double dt, const double *tau,
                       const modes *m, double *out, rk4_stages *st) {
    double a[6], b[6], c[6], d[6], y[6];
    const int stuck = any_stuck(m);
#define ACCEL(state, keep, acc)                          \
    (stuck ? accel_stuck(r, state, tau, m, keep, acc) \
           : accel_signed(r, state, tau, m->s, keep, acc))
    const double half = 0.5 * dt;
    ACCEL(x, 1, a);
    for (int j = 0; j < 3; j++) y[j] = x[j] + half * x[3 + j], y[3 + j] = x[3 + j] + half * a[j];
    ACCEL(y, 0, b);
    for (int j = 0; j < 3; j++) b[3 + j] = y[3 + j]; /* w = v + dt/2 a */
    for (int j = 0; j < 3; j++) y[j] = x[j] + half * b[3 + j], y[3 + j] = x[3 + j] + half * b[j];
    ACCEL(y, 0, c);
    for (int j = 0; j < 3; j++) c[3 + j] = y[3 + j]; /* x = v + dt/2 b */
    for (int j = 0; j < 3; j++) y[j] = x[j] + dt * c[3 + j], y[3 + j] = x[3 + j] + dt * c[j];
    ACCEL(y, 0, d);
#undef ACCEL
    const double sixth = dt / 6.0;
    for (int j = 0; j < 3; j++) {
        const double v = x[3 + j], w = b[3 + j], xx = c[3 + j], yy = y[3 + j];
        out[j] = x[j] + sixth * (v + 2 * w + 2 * xx + yy);
        out[3 + j] = x[3 + j] + sixth * (a[j] + 2 * b[j] + 2 * c[j] + d[j]);
        if (st)
            st->v[j] = v, st->w[j] = w, st->xs[j] = xx, st->y[j] = yy, st->a[j] = a[j],
            st->b[j] = b[j], st->c[j] = c[j], st->d[j] = d[j];
    }
}

/* integrator.dense_component: component i (q1..q3, v1..v3) at t in [0, span] of the
 * continuous extension of the RK4 step of length span from x with stages st (the
 * classical one, third order; the step's own end at t = span). */
static double dense_component(const double *x, double span, const rk4_stages *st, double t,
                              int i) {
    const double u = t / span;
    const double b1 = u * (1.0 + u * (-1.5 + u * (2.0 / 3.0)));
    const double b2 = u * u * (1.0 - u * (2.0 / 3.0));
    const double b4 = u * u * (-0.5 + u * (2.0 / 3.0));
    if (i < 3) return x[i] + span * (b1 * st->v[i] + b2 * (st->w[i] + st->xs[i]) + b4 * st->y[i]);
    const int j = i - 3;
    return x[i] + span * (b1 * st->a[j] + b2 * (st->b[j] + st->c[j]) + b4 * st->d[j]);
}

/* integrator.stick_ratio (keep: see terms_at) */
static double stick_ratio(plant_run *r, const double *x, const double *tau, const modes *m,
                          int j, int keep) {
    double out[6];
    accel_stuck(r, x, tau, m, keep, out);
    return out[3 + j];
}

/* integrator._modes_consistent */
static int modes_consistent(plant_run *r, const double *x, const double *tau,
                            const modes *m, const int *check, int n) {
    double acc[6];
    accel_stuck(r, x, tau, m, 1, acc);
    for (int i = 0; i < n; i++) {
        const int j = check[i];
        if (m->k[j] ? fabs(acc[3 + j]) > 1.0 : acc[j] * m->s[j] <= 0.0) return 0;
    }
    return 1;
}

/* integrator.resolve_rest: the one consistent combination of modes of the tubes at
 * rest, tried in REST_MODES order per tube (the first tube slowest); else all held. */
static modes resolve_rest(plant_run *r, const double *x, const double *tau, modes m,
                          const int *at_rest, int n) {
    int count = 1;
    for (int i = 0; i < n; i++) count *= 3;
    for (int code = 0; code < count; code++) {
        modes trial = m;
        for (int pos = 0, div = count / 3; pos < n; pos++, div /= 3) {
            const double mode = REST_MODES[(code / div) % 3];
            trial.s[at_rest[pos]] = mode;
            trial.k[at_rest[pos]] = mode == 0.0;
        }
        if (modes_consistent(r, x, tau, &trial, at_rest, n)) return trial;
    }
    for (int i = 0; i < n; i++) m.s[at_rest[i]] = 0.0, m.k[at_rest[i]] = 1;
    return m;
}

/* What an event search evaluates (the lambdas of integrator._first_event): functions of
 * the step's continuous extension, so that a search costs no RK4 step (a slip margin, one
 * evaluation of the dynamics per iteration). */
typedef struct {
    plant_run *r;
    const double *x, *tau;
    const modes *m;
    const rk4_stages *st;
    double span;
    int j;
    int kind; /* 0: v_j(t), 1: v_j(t) / t, 2: slip margin |s*_j(t)| - 1 */
} event_fn;

/* keep: 1 at the step's own states (x, end), 0 at the extension's (never met again) */
static double slip_margin(const event_fn *e, const double *xt, int keep) {
    return fabs(stick_ratio(e->r, xt, e->tau, e->m, e->j, keep)) - 1.0;
}

static double event_value(const event_fn *e, double t) {
    if (e->kind == 0) return dense_component(e->x, e->span, e->st, t, 3 + e->j);
    if (e->kind == 1) return dense_component(e->x, e->span, e->st, t, 3 + e->j) / t;
    double xt[6];
    for (int i = 0; i < 6; i++) xt[i] = dense_component(e->x, e->span, e->st, t, i);
    return slip_margin(e, xt, 0);
}

/* integrator.event_time: Illinois regula falsi for the root in (0, span]. */
static double event_time(double f0, double f1, double span, const event_fn *e) {
    double lo = 0.0, hi = span, f_lo = f0, f_hi = f1;
    int side = 0;
    for (int it = 0; it < 60; it++) {
        if (hi - lo <= EVENT_TIME_TOLERANCE * span) break;
        double mid = (lo * f_hi - hi * f_lo) / (f_hi - f_lo);
        if (!(lo < mid && mid < hi)) mid = 0.5 * (lo + hi);
        const double f_mid = event_value(e, mid);
        if (f_mid == 0.0) return mid;
        if ((f_mid > 0) == (f_lo > 0)) {
            lo = mid, f_lo = f_mid;
            if (side == -1) f_hi *= 0.5;
            side = -1;
        } else {
            hi = mid, f_hi = f_mid;
            if (side == 1) f_lo *= 0.5;
            side = 1;
        }
    }
    return hi;
}

/* integrator._first_event: earliest event time in (0, span] of the step from x to end
 * (stages st), its joint and kind (0 reversal, 1 breakaway); returns 0 if there is none. */
static int first_event(plant_run *r, const double *x, const double *end, const rk4_stages *st,
                       double span, const double *tau, const modes *m, double *t_ev,
                       int *joint, int *kind) {
    int found = 0;
    for (int j = 0; j < 3; j++) {
        event_fn e = {r, x, tau, m, st, span, j, 0};
        double t_j;
        int k;
        if (!m->k[j] && end[3 + j] * m->s[j] < 0.0) {
            if (x[3 + j] == 0.0) {
                double acc[6];
                accel_stuck(r, x, tau, m, 1, acc);
                e.kind = 1;
                t_j = event_time(acc[j], end[3 + j] / span, span, &e);
            } else {
                t_j = event_time(x[3 + j], end[3 + j], span, &e);
            }
            k = 0;
        } else if (m->k[j]) {
            e.kind = 2;
            const double margin_end = slip_margin(&e, end, 1);
            if (!(margin_end > 0.0)) continue;
            t_j = event_time(slip_margin(&e, x, 1), margin_end, span, &e);
            k = 1;
        } else {
            continue;
        }
        if (!found || t_j < *t_ev) *t_ev = t_j, *joint = j, *kind = k, found = 1;
    }
    return found;
}

/* d/dt of dense_component(x, span, st, t, 3 + j) (integrator.dense_slope), m/s^2. */
static double dense_slope(double span, const rk4_stages *st, double t, int j) {
    const double u = t / span;
    const double b1 = 1.0 + u * (-3.0 + u * 2.0), b2 = u * (2.0 - u * 2.0);
    const double b4 = u * (-1.0 + u * 2.0);
    return b1 * st->a[j] + b2 * (st->b[j] + st->c[j]) + b4 * st->d[j];
}

/* integrator.step_to_reversal: the state (y) at the reversal of tube j located at t on
 * the extension, and its time. The RK4 step to t is made; one Newton step on the tube's
 * RK4 velocity there (with the extension's slope) gives the correction dt to the time,
 * and every tube is carried over dt to second order (q += dt (v + dt a / 2), v += dt a,
 * a the extension's slope). Without a usable step (zero slope, or outside (0, span])
 * the state at t is kept. */
static double step_to_reversal(plant_run *r, const double *x, const rk4_stages *st,
                               double span, const double *tau, const modes *m, int j,
                               double t, double *y) {
    rk4_frozen(r, x, t, tau, m, y, NULL);
    const double slope = dense_slope(span, st, t, j);
    if (slope == 0.0) return t;
    const double dt = -y[3 + j] / slope, next = t + dt;
    if (!(0.0 < next && next <= span)) return t;
    for (int i = 0; i < 3; i++) {
        const double a = dense_slope(span, st, t, i);
        y[i] += dt * (y[3 + i] + 0.5 * dt * a);
        y[3 + i] += dt * a;
    }
    return next;
}

/* integrator.after_event */
static modes after_event(plant_run *r, double *x, const double *tau, modes m, int joint,
                         int kind) {
    if (kind == 0) {
        x[3 + joint] = 0.0;
        m.s[joint] = 0.0, m.k[joint] = 1;
    } else {
        const double ratio = stick_ratio(r, x, tau, &m, joint, 1);
        m.s[joint] = ratio > 0 ? 1.0 : -1.0, m.k[joint] = 0;
    }
    int at_rest[3], n = 0;
    for (int j = 0; j < 3; j++)
        if (m.k[j]) at_rest[n++] = j;
    return resolve_rest(r, x, tau, m, at_rest, n);
}

/* integrator._substep: advance x by dt in place. */
static void substep(plant_run *r, double *x, double dt, const double *tau) {
    modes m = {{sign_of(x[3]), sign_of(x[4]), sign_of(x[5])}, {0, 0, 0}};
    double end[6];
    if (r->p->gain == 0.0) {
        rk4_frozen(r, x, dt, tau, &m, end, NULL);
        memcpy(x, end, sizeof end);
        return;
    }
    int at_rest[3], n = 0;
    for (int j = 0; j < 3; j++)
        if (m.s[j] == 0.0) at_rest[n++] = j;
    if (n) m = resolve_rest(r, x, tau, m, at_rest, n);
    double remaining = dt;
    for (int i = 0; i < MAX_EVENTS_PER_SUBSTEP; i++) {
        double t_event, y[6];
        int joint, kind;
        rk4_stages st;
        rk4_frozen(r, x, remaining, tau, &m, end, &st);
        if (!first_event(r, x, end, &st, remaining, tau, &m, &t_event, &joint, &kind)) {
            memcpy(x, end, sizeof end);
            return;
        }
        if (kind == 0)
            t_event = step_to_reversal(r, x, &st, remaining, tau, &m, joint, t_event, y);
        else
            rk4_frozen(r, x, t_event, tau, &m, y, NULL);
        memcpy(x, y, sizeof y);
        m = after_event(r, x, tau, m, joint, kind);
        remaining -= t_event;
        if (remaining <= EVENT_TIME_TOLERANCE * dt) return;
    }
    rk4_frozen(r, x, remaining, tau, &m, end, NULL);
    memcpy(x, end, sizeof end);
}

void hha_plant_set(hha_plant *p, const double *c, double gain, const double *lo,
                   const double *hi) {
    memcpy(p->c, c, sizeof p->c);
    p->gain = gain;
    memcpy(p->lo, lo, sizeof p->lo);
    memcpy(p->hi, hi, sizeof p->hi);
    hha_dynamics_constants(p->c, p->k);
}

size_t hha_plant_size(void) { return sizeof(hha_plant); }

void hha_disturbance(double gain, const double x[6], double d[3]) {
    for (int j = 0; j < 3; j++)
        d[j] = gain * (DIST[j][0] + DIST[j][1] * x[3 + j] + DIST[j][2] * sin(x[j]) +
                       DIST[j][3] * sign_of(x[3 + j]));
}

/* integrator._check_state: 0 if finite and inside the strokes, else a failure code. */
static int check_state(const hha_plant *p, const double *x, int *joint) {
    for (int j = 0; j < 3; j++)
        if (!isfinite(x[j]) || !isfinite(x[3 + j])) return HHA_STEP_NOT_FINITE;
    for (int j = 0; j < 3; j++)
        if (!(p->lo[j] <= x[j] && x[j] <= p->hi[j])) return *joint = j, HHA_STEP_LEFT_STROKE;
    return HHA_STEP_OK;
}

int hha_step(const hha_plant *p, double t, double h, int substeps, const double tau[3],
             double x[6], double d[3], hha_failure *why) {
    return hha_step_seeded(p, t, h, substeps, tau, x, d, why, NULL);
}

/* integrator.rk4_step */
int hha_step_seeded(const hha_plant *p, double t, double h, int substeps, const double tau[3],
                    double x[6], double d[3], hha_failure *why, const hha_terms *seed) {
    if (!(isfinite(h) && h > 0) || substeps < 1 || !isfinite(tau[0]) || !isfinite(tau[1]) ||
        !isfinite(tau[2]))
        return HHA_STEP_BAD_ARGUMENT;
    fexcept_t saved;
    fegetexceptflag(&saved, FE_INVALID | FE_DIVBYZERO);
    double y[6], before[6];
    memcpy(y, x, sizeof y);
    const double dt = h / substeps;
    int code = HHA_STEP_OK, joint = 0;
    plant_run r = {p, {{0, {0}, {0}}}, 0};
    if (seed && seed->valid) r.memo[0] = *seed, r.next = 1;
    for (int k = 0; k < substeps && code == HHA_STEP_OK; k++) {
        memcpy(before, y, sizeof y);
        feclearexcept(FE_INVALID | FE_DIVBYZERO);
        substep(&r, y, dt, tau);
        if (fetestexcept(FE_INVALID | FE_DIVBYZERO)) { /* Python: ValueError, ZeroDivision */
            code = HHA_STEP_NOT_ASSEMBLED;
            if (why) why->t = t + k * dt, memcpy(why->x, before, sizeof before);
        } else if ((code = check_state(p, y, &joint)) != HHA_STEP_OK && why) {
            why->t = t + (k + 1) * dt, why->joint = joint, memcpy(why->x, y, sizeof y);
        }
    }
    fesetexceptflag(&saved, FE_INVALID | FE_DIVBYZERO);
    if (code != HHA_STEP_OK) return code;
    memcpy(x, y, sizeof y);
    if (d) hha_disturbance(p->gain, x, d);
    return HHA_STEP_OK;
}

/* dynamics.inverse_dynamics_of(p)'s thrust: the stroke check as its three chained
 * comparisons (lo <= q <= hi, false for NaN), then dynamics_terms and each row of
 * M a + (C dq) + G summed left to right as Python does. Python raises on a math domain
 * error (ValueError), a division by zero and a ** overflow (OverflowError); C flags
 * FE_INVALID, FE_DIVBYZERO, FE_OVERFLOW instead, so any of them hands the call back. */
int hha_inverse_dynamics(const hha_plant *p, const double in[9], double tau[3]) {
    return hha_inverse_dynamics_terms(p, in, tau, NULL);
}

int hha_inverse_dynamics_terms(const hha_plant *p, const double in[9], double tau[3],
                               hha_terms *terms) {
    const double *q = in, *dq = in + 3, *a = in + 6;
    if (terms) terms->valid = 0;
    for (int j = 0; j < 3; j++)
        if (!(p->lo[j] <= q[j] && q[j] <= p->hi[j])) return HHA_ID_LEFT_STROKE;
    const int watched = FE_INVALID | FE_DIVBYZERO | FE_OVERFLOW;
    fexcept_t saved;
    fegetexceptflag(&saved, watched);
    feclearexcept(watched);
    double t[12], out[3];
    hha_dynamics_terms(q[0], q[1], q[2], dq[0], dq[1], dq[2], p->c, p->k, t);
    const double m[3][3] = {{t[0], t[1], t[2]}, {t[1], t[3], t[4]}, {t[2], t[4], t[5]}};
    for (int j = 0; j < 3; j++) /* m_j1 a1 + m_j2 a2 + m_j3 a3 + h_j + g_j */
        out[j] = m[j][0] * a[0] + m[j][1] * a[1] + m[j][2] * a[2] + t[6 + j] + t[9 + j];
    const int raised = fetestexcept(watched);
    fesetexceptflag(&saved, watched);
    if (raised) return HHA_ID_FP_EXCEPTION;
    memcpy(tau, out, sizeof out);
    if (terms)
        terms->valid = 1, memcpy(terms->x, in, sizeof terms->x), memcpy(terms->t, t, sizeof t);
    return HHA_ID_OK;
}
