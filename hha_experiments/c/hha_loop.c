/* The closed loop as one call (see hha_loop.h): the order of hha_experiments/cosim.py's
 * CoSimulation.step, the plant's hha_step and the law's hha_controller_step as they are.
 * Build with -ffp-contract=off (no fused multiply-add), as every C file of the project. */
#include "hha_loop.h"

#include <math.h>
#include <string.h>

size_t hha_loop_config_size(void) { return sizeof(hha_loop_config); }
size_t hha_loop_result_size(void) { return sizeof(hha_loop_result); }
size_t hha_loop_sums_size(void) { return sizeof(hha_loop_sums); }

/* ------------------------------------------------------------------ metrics */

static void sum_add(hha_sum *a, double x) { /* Neumaier's compensated sum */
    const double t = a->s + x;
    a->c += fabs(a->s) >= fabs(x) ? (a->s - t) + x : (x - t) + a->s;
    a->s = t;
}

static double sum_value(const hha_sum *a) { return a->s + a->c; }

/* x > m or NaN: numpy's max propagates NaN. */
static double max_nan(double m, double x) { return (x > m || isnan(x)) ? x : m; }

/* metrics.estimated_disturbance for one row, minus D: -(M0(q) z3)_j - D_j, N; known: the
 * model's dynamics terms at the row's state, or NULL (then they are evaluated). */
static void estimate_error(const hha_plant *model, const double *known, const double *row,
                           double err[3]) {
    double t[12];
    const double *q = row + 1, *z3 = row + 19, *d = row + 22;
    if (known) memcpy(t, known, sizeof t);
    else hha_dynamics_terms(q[0], q[1], q[2], 0.0, 0.0, 0.0, model->c, model->k, t);
    const double m[3][3] = {{t[0], t[1], t[2]}, {t[1], t[3], t[4]}, {t[2], t[4], t[5]}};
    for (int j = 0; j < 3; j++)
        err[j] = -(m[j][0] * z3[0] + m[j][1] * z3[1] + m[j][2] * z3[2]) - d[j];
}

/* One row into the accumulators (metrics._joint's terms, row by row). */
static void accumulate(hha_loop_sums *a, const double *row, const hha_plant *model,
                       const double *known) {
    const double t = row[0], *e = row + 10, *tau = row + 13;
    const int after = t >= a->after - 1e-12, chat = t >= a->w_lo - 1e-12;
    const double hi = a->t_end < a->w_hi ? a->t_end : a->w_hi;
    const int window = t >= a->w_lo - 1e-12 && t <= hi + 1e-12;
    double err[3] = {0.0, 0.0, 0.0};
    if (window && a->observed) estimate_error(model, known, row, err);
    for (int j = 0; j < 3; j++) {
        const double abs_e = fabs(e[j]);
        if (a->rows == 0) a->e0[j] = e[j], a->far[j] = -INFINITY, a->peak_tau[j] = -INFINITY;
        if (a->e0[j] != 0.0) a->far[j] = max_nan(a->far[j], -(a->e0[j] > 0 ? 1.0 : -1.0) * e[j]);
        if (after) a->peak[j] = a->peak_rows ? max_nan(a->peak[j], abs_e) : abs_e;
        if (abs_e > a->band) a->last_out[j] = a->rows;
        a->peak_tau[j] = max_nan(a->peak_tau[j], fabs(tau[j]));
        if (window) sum_add(&a->e2[j], e[j] * e[j]), sum_add(&a->est2[j], err[j] * err[j]);
        if (a->rows > 0) /* np.trapezoid: diff(t) * (y[1:] + y[:-1]) / 2 */
            sum_add(&a->energy[j], (t - a->t_prev) * (tau[j] * tau[j] + a->tau_prev[j] *
                                                      a->tau_prev[j]) / 2.0);
        if (chat && a->chat_prev) sum_add(&a->chat[j], fabs(tau[j] - a->tau_prev[j]));
        a->tau_prev[j] = tau[j];
    }
    a->peak_rows += after;
    a->window += window;
    a->chat_prev = chat;
    a->t_prev = t;
    a->rows += 1;
}

void hha_loop_metrics(const hha_loop_sums *a, double out[HHA_LOOP_METRICS * 3]) {
    const double span = a->t_end - a->w_lo;
    for (int j = 0; j < 3; j++) {
        const long last = a->last_out[j];
        double settling = a->t0; /* never outside the band: the first row's time */
        if (last == a->rows - 1) settling = NAN;
        else if (last >= 0) settling = a->t0 + (double)(last + 1) * a->h;
        const double far = a->far[j] > 0.0 || isnan(a->far[j]) ? a->far[j] : 0.0;
        out[0 * 3 + j] = a->peak_rows ? a->peak[j] : NAN;
        out[1 * 3 + j] = a->window ? sqrt(sum_value(&a->e2[j]) / (double)a->window) : NAN;
        out[2 * 3 + j] = a->e0[j] != 0.0 ? far : NAN;
        out[3 * 3 + j] = settling;
        out[4 * 3 + j] = a->peak_tau[j];
        out[5 * 3 + j] = sum_value(&a->energy[j]);
        out[6 * 3 + j] = span > 0 ? sum_value(&a->chat[j]) / span : NAN;
        out[7 * 3 + j] = a->observed && a->window ? sqrt(sum_value(&a->est2[j]) /
                                                         (double)a->window) : NAN;
    }
}

/* ------------------------------------------------------------------ the loop */

/* cosim.state_ok, then check_state's verdict: 0, HHA_LOOP_NOT_FINITE or LEFT_STROKE. */
static int state_problem(const hha_loop_config *cfg, const double x[6], int *joint) {
    int inside = 1;
    for (int j = 0; j < 3; j++) inside &= cfg->lo[j] <= x[j] && x[j] <= cfg->hi[j];
    if (inside && isfinite(x[3]) && isfinite(x[4]) && isfinite(x[5])) return 0;
    for (int j = 0; j < 6; j++)
        if (!isfinite(x[j])) return HHA_LOOP_NOT_FINITE;
    for (int j = 0; j < 3; j++)
        if (!(cfg->lo[j] <= x[j] && x[j] <= cfg->hi[j])) return *joint = j, HHA_LOOP_LEFT_STROKE;
    return 0;
}

/* One row in results.COLUMNS order (pack_row); z3 is NaN without the ESO, as
 * SlidingModeController reports it (the law's output holds 0 there, as its FMU). */
static void record(double *row, double t, const double x[6], const hha_controller_output *o,
                   int observed, const double d[3]) {
    row[0] = t;
    for (int j = 0; j < 3; j++) {
        row[1 + j] = x[j], row[4 + j] = x[3 + j], row[7 + j] = o->qref[j];
        row[10 + j] = o->e[j], row[13 + j] = o->tau[j], row[16 + j] = o->S[j];
        row[19 + j] = observed ? o->z3[j] : NAN;
        row[22 + j] = d[j], row[25 + j] = o->lambda[j];
    }
}

/* The arm of the law's nominal model has the coefficients of *p (then the dynamics terms
 * the law evaluates at a state are the ones *p gives there, the same doubles). */
static int same_arm(const hha_controller *law, const hha_plant *p) {
    return p && law->params.nominal_model == HHA_CTRL_HHA_ARM &&
           memcmp(law->arm.c, p->c, sizeof p->c) == 0 && memcmp(law->arm.k, p->k, sizeof p->k) == 0;
}

int hha_loop_run(const hha_plant *plant, hha_controller *law, const hha_loop_config *cfg,
                 double *rows, hha_loop_sums *sums, const hha_plant *model,
                 hha_loop_result *r) {
    double x[6], d[3], scratch[HHA_LOOP_COLUMNS];
    const int observed = law->params.kind != HHA_CTRL_SMC;
    const int shared_plant = same_arm(law, plant), shared_model = same_arm(law, model);
    memset(r, 0, sizeof *r);
    memcpy(x, cfg->x0, sizeof x);
    hha_disturbance(plant->gain, x, d); /* the FMU's outputs after initialization */
    for (long n = 0;; n++) {
        const double t = cfg->t0 + (double)n * cfg->h;
        hha_controller_output out;
        r->t = t;
        memcpy(r->x, x, sizeof x);
        if ((r->status = state_problem(cfg, x, &r->joint))) return r->status;
        const int code = hha_controller_step(law, t, x, x + 3, NULL, &out, r->why, sizeof r->why);
        if (code == HHA_CTRL_HELD) return r->status = HHA_LOOP_HELD;
        if (code != HHA_CTRL_OK) return r->status = HHA_LOOP_THRUST;
        const hha_terms *known = law->terms.valid ? &law->terms : NULL; /* at x */
        double *row = rows ? rows + n * HHA_LOOP_COLUMNS : scratch;
        record(row, t, x, &out, observed, d);
        memcpy(r->tau, out.tau, sizeof r->tau);
        if (sums) accumulate(sums, row, model, shared_model && known ? known->t : NULL);
        r->rows = n + 1;
        if (n == cfg->n_steps) return r->status = HHA_LOOP_COMPLETED;
        r->step_code = hha_step_seeded(plant, t, cfg->h, cfg->substeps, out.tau, x, d,
                                       &r->failure, shared_plant ? known : NULL);
        if (r->step_code != HHA_STEP_OK) return r->status = HHA_LOOP_REFUSED;
    }
}
